//! Plain shading composite: reads `normals` (and `ao` when configured),
//! writes `shaded` (Rgba8Unorm) with sao-scene's [`Shader`] (a sun plus an
//! ambient term, the ambient term times the visibility).

use super::{COLOR_FORMAT, COLOR_USAGE, SUN_WORLD};
use crate::kernel::placeholder;
use crate::names::{AO, NORMALS, SHADED};
use crate::{EncodeContext, Node, NodeIo, TextureDesc};
use sao_scene::shade::{ShadeMode, Shader};

/// The plain shading node.
pub struct PlainShading {
    shader: Shader,
    read_ao: bool,
    no_ao: wgpu::TextureView,
}

impl PlainShading {
    /// Compiles the composite; `read_ao`: multiply the ambient term by `ao`.
    pub fn new(device: &wgpu::Device, read_ao: bool) -> Self {
        Self {
            shader: Shader::new(device),
            read_ao,
            no_ao: placeholder(device, wgpu::TextureFormat::R32Float),
        }
    }
}

impl Node for PlainShading {
    fn name(&self) -> &'static str {
        "shading"
    }

    fn io(&self) -> NodeIo {
        NodeIo::default()
            .read(NORMALS)
            .read_if(self.read_ao, AO)
            .write(SHADED, TextureDesc::full(COLOR_FORMAT, COLOR_USAGE))
    }

    fn encode(&self, encoder: &mut wgpu::CommandEncoder, cx: &mut EncodeContext<'_>) {
        let (device, queue, frame, res) = (cx.device, cx.queue, cx.frame, cx.resources);
        let (Some(normals), Some(out)) = (res.view(NORMALS), res.texture(SHADED)) else {
            return;
        };
        let ao = res.view(AO).filter(|_| self.read_ao);
        let mode = if ao.is_some() {
            ShadeMode::WithAo
        } else {
            ShadeMode::WithoutAo
        };
        let sun = frame
            .view
            .view_matrix()
            .transform_vector3(SUN_WORLD)
            .as_vec3();
        cx.bracketed(encoder, "shade", |e| {
            self.shader.encode(
                device,
                queue,
                e,
                normals,
                ao.unwrap_or(&self.no_ao),
                out,
                sun,
                mode,
            )
        });
    }
}
