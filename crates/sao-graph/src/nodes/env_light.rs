//! Environment lighting composite: reads `normals`, and `ao` and
//! `bent_normals` when configured, writes `lit` (Rgba8Unorm). The environment
//! is order-2 SH ([`crate::sh`]) integrated over a cosine cone around the bent
//! normal (the surface normal when there is none) whose opening follows the
//! visibility: darker in crevices, brighter where exposed.

use super::{COLOR_FORMAT, COLOR_USAGE};
use crate::kernel::{Kernel, placeholder, uniform};
use crate::names::{AO, BENT_NORMALS, LIT, NORMALS};
use crate::sh::Sh9;
use crate::{EncodeContext, GraphError, Node, NodeIo, PrepareContext, TextureDesc};
use sao::Projection;
use sao_scene::effects::EnvironmentEffect;

/// Diffuse albedo of every surface (a grey material, as the plain shading's).
const ALBEDO: f32 = 0.8;
/// 9 SH coefficients + 3 rotation columns + ray + flags, one vec4 each.
const UNIFORM_VEC4S: usize = 9 + 3 + 2;

/// The environment-lighting node.
pub struct EnvLighting {
    kernel: Kernel,
    uniform: wgpu::Buffer,
    no_ao: wgpu::TextureView,
    no_bent: wgpu::TextureView,
    sh: Sh9,
    intensity: f32,
    read_ao: bool,
    read_bent: bool,
    bound: Option<(wgpu::BindGroup, (u32, u32))>,
    used_bent: bool,
}

impl EnvLighting {
    /// Compiles the composite for `env` (projected to SH here). `read_ao`:
    /// modulate by `ao`; `read_bent`: use `bent_normals` as the cone axis.
    pub fn new(
        device: &wgpu::Device,
        env: &EnvironmentEffect,
        read_ao: bool,
        read_bent: bool,
    ) -> Self {
        let source = concat!(
            include_str!("../shaders/common.wgsl"),
            include_str!("../shaders/env_light.wgsl")
        );
        Self {
            kernel: Kernel::new(device, "environment lighting", source, "main"),
            uniform: uniform(device, "environment lighting", (UNIFORM_VEC4S * 16) as u64),
            no_ao: placeholder(device, wgpu::TextureFormat::R32Float),
            no_bent: placeholder(device, wgpu::TextureFormat::Rgba16Float),
            sh: crate::environment::sh(env.environment),
            intensity: env.intensity,
            read_ao,
            read_bent: read_ao && read_bent,
            bound: None,
            used_bent: false,
        }
    }

    /// Whether the last frame used bent normals as the cone axis (false when
    /// not configured, or when the SAO node provided none).
    pub fn used_bent_normals(&self) -> bool {
        self.used_bent
    }

    /// The environment's SH coefficients.
    pub fn sh(&self) -> &Sh9 {
        &self.sh
    }
}

impl Node for EnvLighting {
    fn name(&self) -> &'static str {
        "environment lighting"
    }

    fn io(&self) -> NodeIo {
        NodeIo::default()
            .read(NORMALS)
            .read_if(self.read_ao, AO)
            .read_if(self.read_bent, BENT_NORMALS)
            .write(LIT, TextureDesc::full(COLOR_FORMAT, COLOR_USAGE))
    }

    fn prepare(&mut self, cx: &PrepareContext<'_>) -> Result<(), GraphError> {
        let res = cx.resources;
        let f = cx.frame;
        let provided = |name| {
            res.view(name).ok_or(GraphError::NotProvided {
                node: "environment lighting",
                resource: name,
            })
        };
        let normals = provided(NORMALS)?;
        let out = res.get(LIT).ok_or(GraphError::NotProvided {
            node: "environment lighting",
            resource: LIT,
        })?;
        let ao = if self.read_ao {
            provided(AO)?
        } else {
            &self.no_ao
        };
        let bent = res.view(BENT_NORMALS).filter(|_| self.read_bent);
        self.used_bent = bent.is_some();

        let inv = f.view.view_matrix().inverse();
        let (tan_y, perspective) = match f.camera.projection {
            Projection::Perspective { fov_y } => ((0.5 * fov_y).tan(), 1.0),
            Projection::Orthographic { .. } => (0.0, 0.0),
        };
        let aspect = f64::from(f.width) / f64::from(f.height);
        let mut data = [[0.0f32; 4]; UNIFORM_VEC4S];
        for (d, c) in data.iter_mut().zip(self.sh.coeffs) {
            *d = c.extend(0.0).to_array();
        }
        for (i, col) in [inv.x_axis, inv.y_axis, inv.z_axis].into_iter().enumerate() {
            data[9 + i] = col.truncate().as_vec3().extend(0.0).to_array();
        }
        data[12] = [
            (tan_y * aspect) as f32,
            tan_y as f32,
            perspective,
            self.intensity,
        ];
        data[13] = [
            f32::from(u8::from(self.read_ao)),
            f32::from(u8::from(self.used_bent)),
            ALBEDO,
            0.0,
        ];
        cx.queue
            .write_buffer(&self.uniform, 0, bytemuck::cast_slice(&data));

        use wgpu::BindingResource as R;
        let bind_group = self.kernel.bind(
            cx.device,
            &[
                self.uniform.as_entire_binding(),
                R::TextureView(normals),
                R::TextureView(ao),
                R::TextureView(bent.unwrap_or(&self.no_bent)),
                R::TextureView(&out.view),
            ],
        );
        let size = out
            .texture
            .as_ref()
            .map_or((f.width, f.height), |t| (t.width(), t.height()));
        self.bound = Some((bind_group, size));
        Ok(())
    }

    fn encode(&self, encoder: &mut wgpu::CommandEncoder, cx: &mut EncodeContext<'_>) {
        self.kernel.encode(encoder, cx, self.bound.as_ref());
    }
}
