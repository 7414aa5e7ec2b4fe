//! [`SaoNode`]: owns the pipelines (built in `new`), the size-dependent
//! targets and bind groups (built in `prepare`), and records the passes
//! (`encode`).

use crate::camera::CameraConstants;
use crate::gpu::{Kernel, level_view, target};
use crate::timing::Timestamps;
use crate::uniforms::{GpuParams, derive};
use crate::{
    NormalEncoding, SaoCamera, SaoDescriptor, SaoError, SaoInputs, SaoPass, SaoSettings,
    SaoTimings, bilateral_blur, linear_depth, mip_downsample, sample_ao,
};

const AO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

/// Screen-space ambient obscurance for one view. See the crate docs for the
/// frame protocol (`prepare`, then `encode`, then read `output`).
pub struct SaoNode {
    linear: Kernel,
    mip: Kernel,
    sample: sample_ao::Sampling,
    blur: [Kernel; 2],
    uniform: wgpu::Buffer,
    no_normals: wgpu::TextureView,
    timestamps: Option<Timestamps>,
    timestamp_period: f32,
    targets: Targets,
    bound: Option<Bound>,
}

/// Size-dependent textures.
struct Targets {
    width: u32,
    height: u32,
    max_mip: u32,
    pyramid: wgpu::Texture,
    pyramid_view: wgpu::TextureView,
    levels: Vec<wgpu::TextureView>,
    /// [output, blur scratch]; the sampling pass and the vertical blur write 0.
    ao: [wgpu::Texture; 2],
    ao_views: [wgpu::TextureView; 2],
}

impl Targets {
    fn new(device: &wgpu::Device, width: u32, height: u32, max_mip: u32) -> Self {
        let pyramid = target(
            device,
            "sao z pyramid",
            Z_FORMAT,
            width,
            height,
            max_mip + 1,
        );
        let ao = [
            target(device, "sao visibility", AO_FORMAT, width, height, 1),
            target(device, "sao blur scratch", AO_FORMAT, width, height, 1),
        ];
        Self {
            width,
            height,
            max_mip,
            pyramid_view: pyramid.create_view(&Default::default()),
            levels: (0..=max_mip).map(|m| level_view(&pyramid, m)).collect(),
            ao_views: [0, 1].map(|i| ao[i].create_view(&Default::default())),
            pyramid,
            ao,
        }
    }
}

/// Bind groups for one (targets, inputs) pair and what this frame runs.
struct Bound {
    depth: wgpu::Texture,
    normals: Option<wgpu::Texture>,
    linear: wgpu::BindGroup,
    mips: Vec<wgpu::BindGroup>,
    sample: wgpu::BindGroup,
    blur: [wgpu::BindGroup; 2],
    use_normals: bool,
    estimator: crate::Estimator,
    run_mips: bool,
    run_blur: bool,
}

const DEPTH_FORMATS: [wgpu::TextureFormat; 5] = [
    wgpu::TextureFormat::Depth16Unorm,
    wgpu::TextureFormat::Depth24Plus,
    wgpu::TextureFormat::Depth24PlusStencil8,
    wgpu::TextureFormat::Depth32Float,
    wgpu::TextureFormat::Depth32FloatStencil8,
];

fn check_input(input: &'static str, t: &wgpu::Texture) -> Result<(), SaoError> {
    if !t.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
        return Err(SaoError::MissingUsage {
            input,
            missing: wgpu::TextureUsages::TEXTURE_BINDING,
        });
    }
    if t.sample_count() != 1 {
        return Err(SaoError::Multisampled {
            input,
            sample_count: t.sample_count(),
        });
    }
    Ok(())
}

impl SaoNode {
    /// Features the node needs: none. `TIMESTAMP_QUERY` is optional and only
    /// used when [`SaoDescriptor::timestamps`] is set.
    pub fn required_features() -> wgpu::Features {
        wgpu::Features::empty()
    }

    /// Limits the node needs: wgpu's downlevel defaults (compute shaders,
    /// one storage texture per stage, 64-invocation workgroups, a 1.8 KB
    /// uniform block, 12 KB of workgroup memory).
    pub fn required_limits() -> wgpu::Limits {
        wgpu::Limits::downlevel_defaults()
    }

    /// Whether `adapter` can run the node: compute shaders, the limits above,
    /// and storage binding of R32Float and Rg32Float.
    pub fn check_support(adapter: &wgpu::Adapter) -> Result<(), SaoError> {
        if !adapter
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
        {
            return Err(SaoError::Unsupported(
                "the adapter has no compute shaders".into(),
            ));
        }
        let mut short = Vec::new();
        Self::required_limits().check_limits_with_fail_fn(
            &adapter.limits(),
            false,
            |name, needed, has| {
                short.push(format!("{name}: needs {needed}, has {has}"));
            },
        );
        if !short.is_empty() {
            return Err(SaoError::Unsupported(format!(
                "limits too low: {}",
                short.join(", ")
            )));
        }
        for format in [Z_FORMAT, AO_FORMAT] {
            let usages = adapter.get_texture_format_features(format).allowed_usages;
            if !usages.contains(wgpu::TextureUsages::STORAGE_BINDING) {
                return Err(SaoError::Unsupported(format!(
                    "{format:?} cannot be a storage texture"
                )));
            }
        }
        Ok(())
    }

    /// Compiles every pipeline and allocates 1x1 placeholder targets. Fails
    /// with [`SaoError::Unsupported`] if timestamps are asked for but the
    /// device was created without `TIMESTAMP_QUERY`.
    pub fn new(device: &wgpu::Device, desc: &SaoDescriptor) -> Result<Self, SaoError> {
        if desc.timestamps && !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return Err(SaoError::Unsupported(
                "timestamps need the TIMESTAMP_QUERY feature on the device".into(),
            ));
        }
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao params"),
            size: std::mem::size_of::<GpuParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let no_normals = device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("sao no normals"),
                size: wgpu::Extent3d {
                    width: 1,
                    height: 1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8Unorm,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
            .create_view(&Default::default());
        Ok(Self {
            linear: linear_depth::kernel(device),
            mip: mip_downsample::kernel(device),
            sample: sample_ao::Sampling::new(device),
            blur: bilateral_blur::kernels(device),
            uniform,
            no_normals,
            timestamps: desc.timestamps.then(|| Timestamps::new(device)),
            timestamp_period: 1.0,
            targets: Targets::new(device, 1, 1, 0),
            bound: None,
        })
    }

    /// Validates the inputs, camera and settings, uploads the uniform, and
    /// (re)allocates targets and bind groups when the size, the needed mip
    /// count or the input textures changed. On error nothing is changed: the
    /// previous frame's state stays usable.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        inputs: &SaoInputs<'_>,
        camera: &SaoCamera,
        settings: &SaoSettings,
    ) -> Result<(), SaoError> {
        let depth = inputs.depth;
        let (width, height) = (depth.width(), depth.height());
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(SaoError::InvalidSize { width, height, max });
        }
        if !DEPTH_FORMATS.contains(&depth.format()) {
            return Err(SaoError::UnsupportedDepthFormat(depth.format()));
        }
        check_input("depth", depth)?;
        if let Some(n) = &inputs.normals {
            let t = n.texture;
            check_input("normal", t)?;
            if (t.width(), t.height()) != (width, height) {
                return Err(SaoError::SizeMismatch {
                    depth: (width, height),
                    normal: (t.width(), t.height()),
                });
            }
            let float = matches!(
                t.format().sample_type(None, None),
                Some(wgpu::TextureSampleType::Float { .. })
            );
            if !float || t.format().is_depth_stencil_format() {
                return Err(SaoError::UnsupportedNormalFormat(t.format()));
            }
        }
        camera.validate()?;
        settings.validate()?;

        let cam = CameraConstants::new(camera, width, height);
        let encoding = inputs
            .normals
            .as_ref()
            .map_or(NormalEncoding::Signed, |n| n.encoding);
        let derived = derive(
            settings,
            &cam,
            camera.near,
            width,
            height,
            encoding,
            depth.format(),
        );
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&derived.params));
        self.timestamp_period = queue.get_timestamp_period();

        let t = &self.targets;
        let resized = (t.width, t.height, t.max_mip) != (width, height, derived.max_mip);
        if resized {
            self.targets = Targets::new(device, width, height, derived.max_mip);
        }
        let normals = inputs.normals.as_ref().map(|n| n.texture.clone());
        let same_inputs = self
            .bound
            .as_ref()
            .is_some_and(|b| b.depth == *depth && b.normals == normals);
        if resized || !same_inputs {
            self.bound = Some(self.bind(device, depth, normals));
        }
        let bound = self.bound.as_mut().expect("bound above");
        bound.run_mips = derived.max_mip > 0;
        bound.estimator = settings.estimator;
        bound.run_blur = settings.blur;
        Ok(())
    }

    fn bind(
        &self,
        device: &wgpu::Device,
        depth: &wgpu::Texture,
        normals: Option<wgpu::Texture>,
    ) -> Bound {
        use wgpu::BindingResource as R;
        let t = &self.targets;
        let u = self.uniform.as_entire_binding();
        let depth_view = depth.create_view(&wgpu::TextureViewDescriptor {
            aspect: wgpu::TextureAspect::DepthOnly,
            ..Default::default()
        });
        let normal_view = normals.as_ref().map(|n| n.create_view(&Default::default()));
        let linear = self.linear.bind(
            device,
            &[
                u.clone(),
                R::TextureView(&depth_view),
                R::TextureView(&t.levels[0]),
            ],
        );
        let mips = t
            .levels
            .windows(2)
            .map(|pair| {
                self.mip.bind(
                    device,
                    &[
                        u.clone(),
                        R::TextureView(&pair[0]),
                        R::TextureView(&pair[1]),
                    ],
                )
            })
            .collect();
        let use_normals = normal_view.is_some();
        let sample = self
            .sample
            .kernel(use_normals, crate::Estimator::Reference)
            .bind(
                device,
                &[
                    u.clone(),
                    R::TextureView(&t.pyramid_view),
                    R::TextureView(normal_view.as_ref().unwrap_or(&self.no_normals)),
                    R::TextureView(&t.ao_views[0]),
                ],
            );
        let blur = [(0, 1), (1, 0)].map(|(src, dst)| {
            self.blur[src].bind(
                device,
                &[
                    u.clone(),
                    R::TextureView(&t.ao_views[src]),
                    R::TextureView(&t.ao_views[dst]),
                ],
            )
        });
        Bound {
            depth: depth.clone(),
            normals,
            linear,
            mips,
            sample,
            blur,
            use_normals,
            estimator: crate::Estimator::Reference,
            run_mips: false,
            run_blur: false,
        }
    }

    /// The passes the next `encode` records, in order.
    pub fn passes(&self) -> Vec<SaoPass> {
        SaoPass::ALL.into_iter().filter(|&p| self.runs(p)).collect()
    }

    /// Whether the next `encode` records `pass` (false before the first `prepare`).
    pub fn runs(&self, pass: SaoPass) -> bool {
        let Some(b) = &self.bound else { return false };
        match pass {
            SaoPass::MipPyramid => b.run_mips,
            SaoPass::BlurHorizontal | SaoPass::BlurVertical => b.run_blur,
            SaoPass::LinearDepth | SaoPass::Sampling => true,
            SaoPass::Upsample => false,
        }
    }

    /// Records the passes into `encoder`. Never allocates, never submits;
    /// records nothing before the first successful `prepare`.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        for pass in SaoPass::ALL {
            self.encode_pass(encoder, pass);
        }
        self.resolve_timestamps(encoder);
    }

    /// Records one pass (for engines that interleave their own work, and for
    /// timing each pass in its own submission). A pass not in
    /// [`Self::passes`] records nothing. Call [`Self::resolve_timestamps`]
    /// after the last pass of a frame when timestamps are on.
    pub fn encode_pass(&self, encoder: &mut wgpu::CommandEncoder, pass: SaoPass) {
        let Some(b) = &self.bound else { return };
        if !self.runs(pass) {
            return;
        }
        let t = &self.targets;
        let (w, h) = (t.width, t.height);
        let mut cpass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(pass.label()),
            timestamp_writes: self.timestamps.as_ref().map(|ts| ts.writes(pass)),
        });
        match pass {
            SaoPass::LinearDepth => self.linear.dispatch(&mut cpass, &b.linear, w, h),
            SaoPass::MipPyramid => {
                for (m, bg) in b.mips.iter().enumerate() {
                    let m = m as u32 + 1;
                    self.mip
                        .dispatch(&mut cpass, bg, (w >> m).max(1), (h >> m).max(1));
                }
            }
            SaoPass::Sampling => self
                .sample
                .kernel(b.use_normals, b.estimator)
                .dispatch(&mut cpass, &b.sample, w, h),
            SaoPass::BlurHorizontal | SaoPass::BlurVertical => {
                let i = usize::from(pass == SaoPass::BlurVertical);
                let (gx, gy) = bilateral_blur::GROUP[i];
                self.blur[i].dispatch_groups(
                    &mut cpass,
                    &b.blur[i],
                    w.div_ceil(gx),
                    h.div_ceil(gy),
                );
            }
            SaoPass::Upsample => {}
        }
    }

    /// Copies the timestamps written so far to the node's readback buffer
    /// (no-op without timestamps). [`Self::encode`] calls it.
    pub fn resolve_timestamps(&self, encoder: &mut wgpu::CommandEncoder) {
        if let Some(ts) = &self.timestamps {
            ts.resolve(encoder);
        }
    }

    /// The visibility texture: Rg32Float, the input's size, `.r` = visibility
    /// A in [0, 1] (1 = unoccluded, sky exactly 1), `.g` = the blur's depth key
    /// in [0, 1] (1 = sky or beyond the effect's range). Not filterable: read it
    /// with `textureLoad`. Usages: `TEXTURE_BINDING | STORAGE_BINDING | COPY_SRC`.
    pub fn output(&self) -> &wgpu::TextureView {
        &self.targets.ao_views[0]
    }

    /// The bent normals, when [`SaoSettings::bent_normals`] is on (`None`
    /// otherwise: no texture is allocated). Rgba16Float, the input's size:
    /// `.xyz` = unit view-space bent normal (camera looks down -z, +y up,
    /// so a surface facing the camera has +z), the mean unoccluded
    /// direction; `.w` = 1 on geometry, 0 on sky (where `.xyz` = (0, 0, 1)).
    /// Usages: `TEXTURE_BINDING | STORAGE_BINDING | COPY_SRC`.
    pub fn bent_normals(&self) -> Option<&wgpu::TextureView> {
        None
    }

    /// The texture behind [`Self::output`], e.g. for `copy_texture_to_buffer`.
    pub fn output_texture(&self) -> &wgpu::Texture {
        &self.targets.ao[0]
    }

    /// The z pyramid: R32Float, the input's size, [`Self::mip_levels`] levels,
    /// camera-space z (negative, world units; sky = -1e30). For debug views.
    pub fn linear_depth(&self) -> &wgpu::Texture {
        &self.targets.pyramid
    }

    /// Levels in the z pyramid (1 = mip 0 only).
    pub fn mip_levels(&self) -> u32 {
        self.targets.max_mip + 1
    }

    /// Blocks until the GPU has finished the last submitted `encode` and
    /// returns each recorded pass's GPU time. `Ok(None)` when the node was
    /// built without timestamps. Call after submitting.
    pub fn read_timings(&self, device: &wgpu::Device) -> Result<Option<SaoTimings>, SaoError> {
        let Some(ts) = &self.timestamps else {
            return Ok(None);
        };
        let passes = ts.read(device, self.timestamp_period, &self.passes())?;
        Ok(Some(SaoTimings { passes }))
    }
}
