//! Image files the harness writes.

/// Writes a grey PNG of values in [0, 1].
pub fn write_grey_png(
    path: &std::path::Path,
    width: u32,
    height: u32,
    values: &[f32],
) -> image::ImageResult<()> {
    let bytes: Vec<u8> = values
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    image::GrayImage::from_raw(width, height, bytes)
        .expect("size matches")
        .save(path)
}
