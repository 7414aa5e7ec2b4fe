//! Screenshots: the current view read back from the GPU, or the whole window
//! (egui's screenshot of the next frame), saved as PNG.

use crate::{egui, wgpu};
use std::path::Path;

/// Copies an Rgba8Unorm texture to the CPU (sao-testkit's readback).
pub fn read_rgba8(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<image::RgbaImage, String> {
    let bytes = sao_testkit::read_texture(device, queue, texture, 0, 4)?;
    image::RgbaImage::from_raw(texture.width(), texture.height(), bytes)
        .ok_or_else(|| "readback size mismatch".into())
}

/// An egui screenshot (premultiplied sRGB colour) as an RGBA image.
pub fn from_color_image(img: &egui::ColorImage) -> image::RgbaImage {
    let [w, h] = img.size;
    let bytes = img.pixels.iter().flat_map(|c| c.to_array()).collect();
    image::RgbaImage::from_raw(w as u32, h as u32, bytes).expect("size matches")
}

/// Saves `img` as PNG, with a message naming the file on error.
pub fn save_png(img: &image::RgbaImage, path: &Path) -> Result<(), String> {
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
