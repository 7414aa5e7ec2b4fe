//! The built-in effect nodes. Each module's first doc line says what the node
//! reads and writes (resource names in [`crate::names`]).

mod debug_view;
mod env_light;
mod prepass;
mod sao_ao;
mod shade;

pub use debug_view::{DebugMode, DebugView};
pub use env_light::EnvLighting;
pub use prepass::DepthPrepass;
pub use sao_ao::SaoEffect;
pub use shade::PlainShading;

/// Usages of the Rgba8Unorm colour targets the composites write
/// (storage write, then sampled, copied or shown by the caller).
pub(crate) const COLOR_USAGE: wgpu::TextureUsages = wgpu::TextureUsages::STORAGE_BINDING
    .union(wgpu::TextureUsages::TEXTURE_BINDING)
    .union(wgpu::TextureUsages::COPY_SRC);

/// The composites' output format (gamma-encoded, like sao-scene's `Shader`).
pub(crate) const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Where the plain shading's sun comes from (world space; the same as the
/// viewer's and the `render` example's).
pub(crate) const SUN_WORLD: glam::DVec3 = glam::DVec3::new(0.4, 0.8, 0.3);
