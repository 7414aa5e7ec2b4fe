//! The node's size-dependent textures: the z pyramid (and the second depth
//! layer's, only when one is given), the working pair of visibility
//! textures at the working level, the full-resolution output
//! when the working level is reduced, and the bent normals only when asked for.
//! Every target's format is defined here; the passes bind them by these
//! names (data flows targets -> passes -> node).

use crate::gpu::{level_view, target, texture};

/// Visibility through sampling, temporal, blur and upsample (the blur's
/// depth key comes from the z pyramid, so it is not stored beside it).
pub(crate) const AO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
pub(crate) const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
pub(crate) const BENT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Temporal accumulation's history: (mean obscurance with the frame count
/// in its low bits, camera-space z), as f32 bits (`temporal_step.wgsl`).
pub(crate) const HISTORY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;

/// What the targets are sized for; a change reallocates them.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) struct Shape {
    pub width: u32,
    pub height: u32,
    pub max_mip: u32,
    /// Working level (0: full resolution) and its size.
    pub level: u32,
    pub work: (u32, u32),
    pub bent: bool,
    /// Two history targets for temporal accumulation.
    pub temporal: bool,
    /// The compact output's format (R16Float or R8Unorm), if any.
    pub compact: Option<wgpu::TextureFormat>,
    /// A second depth layer's z pyramid.
    pub two_layers: bool,
}

/// A texture and its full view.
pub(crate) struct Target {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl Target {
    fn new(
        device: &wgpu::Device,
        label: &str,
        format: wgpu::TextureFormat,
        size: (u32, u32),
    ) -> Self {
        Self::of(target(device, label, format, size.0, size.1, 1))
    }

    fn of(texture: wgpu::Texture) -> Self {
        Self {
            view: texture.create_view(&Default::default()),
            texture,
        }
    }
}

/// A z pyramid other than the first: its texture, full view and one view per level.
pub(crate) struct Pyramid {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub levels: Vec<wgpu::TextureView>,
}

impl Pyramid {
    fn new(device: &wgpu::Device, label: &str, shape: &Shape) -> Self {
        let texture = target(
            device,
            label,
            Z_FORMAT,
            shape.width,
            shape.height,
            shape.max_mip + 1,
        );
        Self {
            view: texture.create_view(&Default::default()),
            levels: (0..=shape.max_mip)
                .map(|m| level_view(&texture, m))
                .collect(),
            texture,
        }
    }
}

/// One quantity (visibility or bent normals) through the passes: sampling
/// writes `work[0]`, the horizontal blur `work[1]`, the vertical blur
/// `work[0]` again; at a reduced level the upsample writes `full`.
pub(crate) struct Chain {
    pub work: [Target; 2],
    pub full: Option<Target>,
}

impl Chain {
    fn new(device: &wgpu::Device, name: &str, format: wgpu::TextureFormat, shape: &Shape) -> Self {
        let work = [format!("sao {name}"), format!("sao {name} blur scratch")]
            .map(|label| Target::new(device, &label, format, shape.work));
        let full = (shape.level > 0).then(|| {
            Target::new(
                device,
                &format!("sao {name} full resolution"),
                format,
                (shape.width, shape.height),
            )
        });
        Self { work, full }
    }

    /// The final (full-resolution) result.
    pub fn output(&self) -> &Target {
        self.full.as_ref().unwrap_or(&self.work[0])
    }
}

pub(crate) struct Targets {
    pub shape: Shape,
    pub pyramid: wgpu::Texture,
    pub pyramid_view: wgpu::TextureView,
    pub levels: Vec<wgpu::TextureView>,
    /// The second depth layer's z pyramid (same size, levels and point
    /// sample as the first), with [`Shape::two_layers`].
    pub second: Option<Pyramid>,
    pub ao: Chain,
    pub bent: Option<Chain>,
    /// Temporal accumulation's ping-pong history, at the working size.
    pub history: Option<[Target; 2]>,
    /// The compact output, full size: `RENDER_ATTACHMENT | TEXTURE_BINDING |
    /// COPY_SRC`.
    pub compact: Option<Target>,
}

/// Bytes of `texture` at its format's texel size, all mip levels.
fn texture_bytes(texture: &wgpu::Texture) -> u64 {
    let texel = u64::from(texture.format().block_copy_size(None).unwrap_or(0));
    (0..texture.mip_level_count())
        .map(|m| {
            let w = u64::from((texture.width() >> m).max(1));
            let h = u64::from((texture.height() >> m).max(1));
            w * h * texel
        })
        .sum()
}

impl Chain {
    fn bytes(&self) -> u64 {
        self.work
            .iter()
            .chain(&self.full)
            .map(|t| texture_bytes(&t.texture))
            .sum()
    }
}

impl Targets {
    /// Bytes of every texture here (see [`crate::SaoNode::allocated_bytes`]).
    pub fn bytes(&self) -> u64 {
        texture_bytes(&self.pyramid)
            + self
                .second
                .as_ref()
                .map_or(0, |p| texture_bytes(&p.texture))
            + self.ao.bytes()
            + self.bent.as_ref().map_or(0, Chain::bytes)
            + self
                .history
                .iter()
                .flatten()
                .map(|t| texture_bytes(&t.texture))
                .sum::<u64>()
            + self
                .compact
                .as_ref()
                .map_or(0, |t| texture_bytes(&t.texture))
    }

    pub fn new(device: &wgpu::Device, shape: Shape) -> Self {
        let pyramid = target(
            device,
            "sao z pyramid",
            Z_FORMAT,
            shape.width,
            shape.height,
            shape.max_mip + 1,
        );
        Self {
            pyramid_view: pyramid.create_view(&Default::default()),
            levels: (0..=shape.max_mip)
                .map(|m| level_view(&pyramid, m))
                .collect(),
            pyramid,
            second: shape
                .two_layers
                .then(|| Pyramid::new(device, "sao z pyramid (second layer)", &shape)),
            ao: Chain::new(device, "visibility", AO_FORMAT, &shape),
            bent: shape
                .bent
                .then(|| Chain::new(device, "bent normals", BENT_FORMAT, &shape)),
            history: shape.temporal.then(|| {
                [0, 1].map(|i| {
                    Target::new(
                        device,
                        &format!("sao temporal history {i}"),
                        HISTORY_FORMAT,
                        shape.work,
                    )
                })
            }),
            compact: shape.compact.map(|format| {
                Target::of(texture(
                    device,
                    "sao output",
                    format,
                    (shape.width, shape.height),
                    1,
                    wgpu::TextureUsages::RENDER_ATTACHMENT
                        | wgpu::TextureUsages::TEXTURE_BINDING
                        | wgpu::TextureUsages::COPY_SRC,
                ))
            }),
            shape,
        }
    }
}

/// What a pass's `bind` reads: the device, the shared uniform, the node's
/// targets and the 1x1 stand-ins bound where a variant does not use a slot.
pub(crate) struct Resources<'a> {
    pub device: &'a wgpu::Device,
    pub uniform: &'a wgpu::Buffer,
    pub targets: &'a Targets,
    /// A sampled float texture.
    pub unused_texture: &'a wgpu::TextureView,
    /// An Rgba16Float storage texture.
    pub unused_storage: &'a wgpu::TextureView,
}

impl Resources<'_> {
    /// The uniform's binding.
    pub fn uniform(&self) -> wgpu::BindingResource<'_> {
        self.uniform.as_entire_binding()
    }

    /// Bent normals `work[i]` to read, or the stand-in without bent normals.
    pub fn bent_read(&self, i: usize) -> wgpu::BindingResource<'_> {
        let bent = self.targets.bent.as_ref().map(|c| &c.work[i].view);
        wgpu::BindingResource::TextureView(bent.unwrap_or(self.unused_texture))
    }

    /// Bent normals `work[i]` to write, or the stand-in.
    pub fn bent_write(&self, i: usize) -> wgpu::BindingResource<'_> {
        let bent = self.targets.bent.as_ref().map(|c| &c.work[i].view);
        wgpu::BindingResource::TextureView(bent.unwrap_or(self.unused_storage))
    }
}
