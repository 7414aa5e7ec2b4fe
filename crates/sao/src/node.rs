//! [`SaoNode`]: owns the pipelines (built in `new`), the size-dependent
//! targets and bind groups (built in `prepare`), and records the passes
//! (`encode`).

use crate::bilateral_blur::Blur;
use crate::gpu::{captured, target};
use crate::linear_depth::LinearDepth;
use crate::mip_pyramid::MipPyramid;
use crate::sample_ao::SampleAo;
use crate::targets::{AO_FORMAT, BENT_FORMAT, Resources, Shape, Targets, Z_FORMAT};
use crate::timing::Timestamps;
use crate::upsample::Upsample;
use crate::{
    NormalEncoding, NormalSpace, SaoCamera, SaoDescriptor, SaoError, SaoInputs, SaoOutputFormat,
    SaoPass, SaoSettings, SaoTimings, bilateral_blur, linear_depth, mip_pyramid, output, sample_ao,
    upsample,
};
use glam::DMat4;
use sao_core::CameraConstants;
use sao_core::temporal::{camera_step, frame_offsets, history_key, is_cut, is_still};
use sao_core::uniforms::{GpuParams, derive};

/// Temporal accumulation's state between frames.
#[derive(Default)]
struct TemporalState {
    /// The world-to-view matrix given for the coming `prepare`.
    pending_view: Option<DMat4>,
    /// The motion vectors given for the coming `prepare` (texture, scale).
    pending_motion: Option<(wgpu::Texture, [f32; 2])>,
    /// That of the last successful `prepare` with temporal on.
    last_view: Option<DMat4>,
    /// Settings and camera of that `prepare` (a change resets).
    last: Option<(SaoSettings, SaoCamera)>,
    /// [`SaoNode::reset_history`] was called.
    reset: bool,
    /// Frames accumulated since the last reset (the frame index of the
    /// spiral's low-discrepancy offsets).
    frames: u64,
    /// Of those, the frames since the camera last moved.
    still: u64,
    /// Which history target the next frame reads.
    parity: usize,
}

/// Screen-space ambient obscurance for one view. See the crate docs for the
/// frame protocol (`prepare`, then `encode`, then read `output`).
pub struct SaoNode {
    /// The compact output's pass, when [`SaoDescriptor::output`] asks for one.
    compact: Option<(wgpu::TextureFormat, output::Output)>,
    linear: LinearDepth,
    mip: MipPyramid,
    sample: SampleAo,
    blur: Blur,
    upsample: Upsample,
    uniform: wgpu::Buffer,
    /// 1x1 stand-ins bound where a variant does not use a slot: a sampled
    /// float texture and an Rgba16Float storage texture.
    unused_texture: wgpu::TextureView,
    unused_storage: wgpu::TextureView,
    timestamps: Option<Timestamps>,
    timestamp_period: f32,
    targets: Targets,
    bound: Option<Bound>,
    /// The last `prepare` failed: `encode` records nothing until one succeeds.
    stale: bool,
    lost: DeviceLossFlag,
    history: TemporalState,
}

/// Whether the node's device was lost, shared between the device-lost
/// callback and the node. [`SaoNode::watch_device_loss`] installs a callback
/// that sets it; an engine that installs its own callback (wgpu keeps one
/// per device) calls [`DeviceLossFlag::report`] from it instead, on the flag
/// from [`SaoNode::device_loss_flag`]. Once set, every `prepare` returns
/// [`SaoError::DeviceLost`]. Cheap to clone; `Send + Sync`.
#[derive(Clone, Debug, Default)]
pub struct DeviceLossFlag(std::sync::Arc<std::sync::Mutex<Option<String>>>);

impl DeviceLossFlag {
    /// Records a loss (from a `set_device_lost_callback` callback's
    /// arguments). The first report wins.
    pub fn report(&self, reason: wgpu::DeviceLostReason, message: &str) {
        let mut lost = self.0.lock().unwrap_or_else(|p| p.into_inner());
        lost.get_or_insert_with(|| format!("{reason:?}: {message}"));
    }

    /// The recorded loss ("reason: message"), if any.
    pub fn lost(&self) -> Option<String> {
        self.0.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
}

/// Each pass bound to one (targets, inputs) pair, and what this frame runs.
struct Bound {
    depth: wgpu::Texture,
    second: Option<wgpu::Texture>,
    normals: Option<wgpu::Texture>,
    motion: Option<wgpu::Texture>,
    linear: linear_depth::Bound,
    mips: mip_pyramid::Bound,
    sample: sample_ao::Bound,
    blur: bilateral_blur::Bound,
    upsample: Option<upsample::Bound>,
    compact: Option<output::Bound>,
    /// Which history the sampling pass reads this frame (temporal
    /// accumulation, fused into it).
    parity: usize,
    estimator: crate::Estimator,
    /// The spiral's tap count (selects the pipeline with it fixed).
    samples: u32,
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

/// How finely a (supported) depth format stores depth.
fn depth_precision(format: wgpu::TextureFormat) -> sao_core::DepthPrecision {
    use sao_core::DepthPrecision as P;
    match format {
        wgpu::TextureFormat::Depth16Unorm => P::Unorm16,
        wgpu::TextureFormat::Depth24Plus | wgpu::TextureFormat::Depth24PlusStencil8 => P::Unorm24,
        _ => P::Float32,
    }
}

/// A color format the passes can read as float (`texture_2d<f32>`).
fn float_color(format: wgpu::TextureFormat) -> bool {
    matches!(
        format.sample_type(None, None),
        Some(wgpu::TextureSampleType::Float { .. })
    ) && !format.is_depth_stencil_format()
}

fn check_input(input: &'static str, t: &wgpu::Texture) -> Result<(), SaoError> {
    let layers = t.depth_or_array_layers();
    let found = match t.dimension() {
        wgpu::TextureDimension::D1 => Some("a 1D texture".to_string()),
        wgpu::TextureDimension::D3 => Some(format!("a 3D texture of depth {layers}")),
        wgpu::TextureDimension::D2 if layers != 1 => {
            Some(format!("a texture array of {layers} layers"))
        }
        wgpu::TextureDimension::D2 => None,
    };
    if let Some(found) = found {
        return Err(SaoError::UnsupportedTexture { input, found });
    }
    if !t.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
        return Err(SaoError::MissingUsage {
            input,
            missing: wgpu::TextureUsages::TEXTURE_BINDING,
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
    /// four storage textures per stage, of which the sampling pass writes
    /// at most three; 64-invocation workgroups, a 2 KB uniform block, no
    /// workgroup memory).
    pub fn required_limits() -> wgpu::Limits {
        wgpu::Limits::downlevel_defaults()
    }

    /// Whether `adapter` can run the node: compute shaders, the limits above,
    /// and storage binding of R32Float and Rgba16Float.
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
        for format in [Z_FORMAT, AO_FORMAT, BENT_FORMAT] {
            let usages = adapter.get_texture_format_features(format).allowed_usages;
            if !usages.contains(wgpu::TextureUsages::STORAGE_BINDING) {
                return Err(SaoError::Unsupported(format!(
                    "{format:?} cannot be a storage texture"
                )));
            }
        }
        Ok(())
    }

    /// Compiles one pipeline per pass (the variants a frame adds, such as
    /// bent normals, are compiled by the `prepare` that first needs them)
    /// and allocates 1x1 placeholder targets. Fails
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
        let unused =
            |label| target(device, label, BENT_FORMAT, 1, 1, 1).create_view(&Default::default());
        let compact = (desc.output != SaoOutputFormat::R32Float).then(|| {
            let format = desc.output.format();
            (format, output::Output::new(device, format))
        });
        Ok(Self {
            compact,
            linear: LinearDepth::new(device),
            mip: MipPyramid::new(device),
            sample: SampleAo::new(device, desc.sampling),
            blur: Blur::new(device, SaoSettings::default().blur_radius),
            upsample: Upsample::new(device),
            uniform,
            unused_texture: unused("sao unused texture"),
            unused_storage: unused("sao unused storage"),
            timestamps: desc.timestamps.then(|| Timestamps::new(device)),
            timestamp_period: 1.0,
            targets: Targets::new(
                device,
                Shape {
                    width: 1,
                    height: 1,
                    max_mip: 0,
                    level: 0,
                    work: (1, 1),
                    bent: false,
                    temporal: false,
                    compact: None,
                    two_layers: false,
                },
            ),
            bound: None,
            stale: false,
            lost: DeviceLossFlag::default(),
            history: TemporalState::default(),
        })
    }

    /// The camera's world-to-view transform for the frame the next `prepare`
    /// describes (right-handed view space, looking down -z, as
    /// [`SaoCamera`]). Needed before every `prepare` when
    /// [`SaoSettings::temporal`] is on (without it `prepare` fails with
    /// [`SaoError::InvalidSetting`] naming `temporal`) and when the normal
    /// input is in [`crate::NormalSpace::World`] (its rotation part takes
    /// them to view space; [`SaoError::InvalidCamera`] without it); ignored
    /// otherwise.
    /// The history is reprojected with the motion between two frames'
    /// transforms (in f64, so a camera far from the world origin reprojects
    /// exactly); a move of more than 10 radii or a turn of more than 0.35
    /// rad between frames counts as a cut and resets it.
    pub fn set_world_to_view(&mut self, world_to_view: DMat4) {
        self.history.pending_view = Some(world_to_view);
    }

    /// Per-pixel motion for the frame the next `prepare` describes, used by
    /// temporal accumulation to find each pixel's history (moving objects
    /// then keep theirs instead of ghosting for about `cap` frames); `None`,
    /// or not calling it, reprojects with the camera motion alone. Like
    /// [`Self::set_world_to_view`], it applies to the next `prepare` only:
    /// give it every frame. Ignored when [`SaoSettings::temporal`] is off.
    /// `prepare` checks it ([`SaoError::UnsupportedMotion`],
    /// [`SaoError::MissingUsage`], [`SaoError::UnsupportedTexture`]).
    pub fn set_motion_vectors(&mut self, motion: Option<crate::MotionInput<'_>>) {
        self.history.pending_motion = motion.map(|m| (m.texture.clone(), m.scale));
    }

    /// Drops the temporal history: the next frame starts from its own taps
    /// alone (call it on a camera cut the node cannot see, or when the scene
    /// changed under a still camera).
    pub fn reset_history(&mut self) {
        self.history.reset = true;
    }

    /// Frames accumulated since the last reset, this one included (0 when
    /// temporal accumulation is off); the cap does not bound it. A change
    /// of `samples`, `spiral_turns` or the blur settings keeps the history;
    /// any other settings change resets it.
    pub fn frames_accumulated(&self) -> u64 {
        if self.targets.shape.temporal {
            self.history.frames
        } else {
            0
        }
    }

    /// The frames in a row, up to the last prepared one, whose camera had
    /// not moved since the frame before (by more than 1e-4 radii or 1e-5
    /// rad): 0 on a frame where the camera moved or the history reset, and
    /// when temporal accumulation is off. See [`Self::still_frames_if`] for
    /// the count the coming frame will have.
    pub fn still_frames(&self) -> u64 {
        if self.targets.shape.temporal {
            self.history.still
        } else {
            0
        }
    }

    /// The [`Self::still_frames`] the next `prepare` will report if it is
    /// given `world_to_view` (and the same settings, camera and size): the
    /// last count plus one when the camera has not moved since the last
    /// prepared frame, 0 when it moved, before the first frame and when
    /// temporal accumulation is off. What
    /// [`crate::SaoBudget::settings_with_history`] wants before this
    /// frame's `prepare`, so the frame a move starts on gets its full taps.
    pub fn still_frames_if(&self, world_to_view: &DMat4) -> u64 {
        let t = &self.history;
        match (self.targets.shape.temporal, t.last_view, t.last) {
            (true, Some(last), Some((s, _)))
                if is_still(camera_step(last * world_to_view.inverse(), s.radius)) =>
            {
                t.still + 1
            }
            _ => 0,
        }
    }

    /// Installs a device-lost callback on `device` (replacing any callback
    /// already installed there: wgpu keeps one per device) that marks this
    /// node's [`DeviceLossFlag`]; the next `prepare` then returns
    /// [`SaoError::DeviceLost`] instead of calling into a dead device.
    pub fn watch_device_loss(&self, device: &wgpu::Device) {
        let flag = self.lost.clone();
        device.set_device_lost_callback(move |reason, message| flag.report(reason, &message));
    }

    /// The flag `prepare` checks for a lost device, for an engine that
    /// forwards its own device-lost callback ([`DeviceLossFlag::report`]).
    pub fn device_loss_flag(&self) -> DeviceLossFlag {
        self.lost.clone()
    }

    /// Bytes of GPU memory the node holds now: every texture (all mip
    /// levels, at their formats' sizes) and buffer it allocated, including
    /// its uniform, placeholders and timestamp buffers. Textures are counted
    /// at their nominal size; drivers may pad them.
    pub fn allocated_bytes(&self) -> u64 {
        let placeholders = 2 * BENT_FORMAT.block_copy_size(None).unwrap_or(8) as u64;
        self.targets.bytes()
            + self.uniform.size()
            + placeholders
            + self.timestamps.as_ref().map_or(0, Timestamps::bytes)
    }

    /// Validates the inputs, camera and settings, uploads the uniform, and
    /// (re)allocates targets and bind groups when the size, the needed mip
    /// count or the input textures changed. New targets and bind groups are
    /// created inside wgpu error scopes and replace the old ones only when
    /// wgpu accepted them ([`SaoError::Wgpu`], [`SaoError::OutOfMemory`]
    /// otherwise). The sampling pass is compiled for its tap count
    /// ([`SaoSettings::samples`]): the first `prepare` with a new count (or
    /// a new estimator, normal input or bent-normal setting) compiles that
    /// one pipeline; the four most recently used are kept, so moving between
    /// a few presets or budget rungs compiles each once. The other passes'
    /// variants (bent normals, motion vectors, a new blur radius) are
    /// compiled by the first `prepare` that needs them, once.
    ///
    /// On any error nothing the node holds is replaced (pipelines it compiled
    /// stay in its caches) and the output keeps
    /// the last good frame's values, but the node is *stale*: `encode`
    /// records nothing and [`Self::passes`] is empty until a `prepare`
    /// succeeds, so it never recomputes from the inputs of an earlier frame
    /// (a depth texture the engine may have reused or abandoned).
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        inputs: &SaoInputs<'_>,
        camera: &SaoCamera,
        settings: &SaoSettings,
    ) -> Result<(), SaoError> {
        let result = self.try_prepare(device, queue, inputs, camera, settings);
        self.stale = result.is_err();
        result
    }

    fn try_prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        inputs: &SaoInputs<'_>,
        camera: &SaoCamera,
        settings: &SaoSettings,
    ) -> Result<(), SaoError> {
        // What was given for this frame is used by this prepare only,
        // whatever its outcome: a later frame never sees an earlier one's.
        let pending_view = self.history.pending_view.take();
        let pending_motion = self.history.pending_motion.take();
        if let Some(reason) = self.lost.lost() {
            return Err(SaoError::DeviceLost(reason));
        }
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
        if let Some(second) = inputs.second_layer {
            check_input("second layer", second)?;
            let mismatch = |what, depth: String, second: String| {
                Err(SaoError::SecondLayerMismatch {
                    what,
                    depth,
                    second,
                })
            };
            if (second.width(), second.height()) != (width, height) {
                return mismatch(
                    "size",
                    format!("{width}x{height}"),
                    format!("{}x{}", second.width(), second.height()),
                );
            }
            if second.format() != depth.format() {
                return mismatch(
                    "format",
                    format!("{:?}", depth.format()),
                    format!("{:?}", second.format()),
                );
            }
            if second.sample_count() != depth.sample_count() {
                return mismatch(
                    "sample count",
                    depth.sample_count().to_string(),
                    second.sample_count().to_string(),
                );
            }
        }
        if let Some(n) = &inputs.normals {
            let t = n.texture;
            check_input("normal", t)?;
            if (t.width(), t.height()) != (width, height) {
                return Err(SaoError::SizeMismatch {
                    depth: (width, height),
                    normal: (t.width(), t.height()),
                });
            }
            if !float_color(t.format()) {
                return Err(SaoError::UnsupportedNormalFormat(t.format()));
            }
        }
        camera.validate()?;
        settings.validate()?;
        // Motion vectors matter only to temporal accumulation.
        let motion_input = pending_motion.filter(|_| settings.temporal.is_some());
        if let Some((m, scale)) = &motion_input {
            check_input("motion", m)?;
            let unusable = |why: String| Err(SaoError::UnsupportedMotion(why));
            if (m.width(), m.height()) != (width, height) {
                return unusable(format!(
                    "{}x{}, depth is {width}x{height}: they must match",
                    m.width(),
                    m.height()
                ));
            }
            if m.sample_count() > 1 {
                return unusable(format!("multisampled ({} samples)", m.sample_count()));
            }
            if !float_color(m.format()) || m.format().components() < 2 {
                return unusable(format!(
                    "format {:?} (needs a float-sampleable color format of two or more channels)",
                    m.format()
                ));
            }
            if !scale.iter().all(|v| v.is_finite()) {
                return unusable(format!("scale {scale:?} is not finite"));
            }
        }

        let view = match (settings.temporal, pending_view) {
            (Some(_), None) => {
                return Err(SaoError::InvalidSetting {
                    name: "temporal",
                    value: f64::from(settings.temporal.unwrap_or(0)),
                    valid: "needs SaoNode::set_world_to_view before each prepare",
                });
            }
            (_, v) => v,
        };
        if view.is_some_and(|v| !v.is_finite()) {
            return Err(SaoError::InvalidCamera {
                reason: "the world-to-view transform is not finite",
            });
        }

        let cam = CameraConstants::new(camera, width, height);
        let encoding = inputs
            .normals
            .as_ref()
            .map_or(NormalEncoding::Signed, |n| n.encoding);
        let mut derived = derive(
            settings,
            &cam,
            camera.near,
            width,
            height,
            encoding,
            depth_precision(depth.format()),
        );

        let shape = Shape {
            width,
            height,
            max_mip: derived.max_mip,
            level: derived.level,
            work: derived.work,
            bent: settings.bent_normals,
            temporal: settings.temporal.is_some(),
            compact: self.compact.as_ref().map(|c| c.0),
            two_layers: inputs.second_layer.is_some(),
        };
        // Temporal: this frame's spiral offsets, the reprojection, and whether
        // the history may be used (committed to self.history only on success).
        let shape_changed = self.targets.shape != shape;
        let (mut next_frames, mut next_still) = (0, 0);
        if let (Some(cap), Some(view)) = (settings.temporal, view) {
            let t = &self.history;
            let motion = t.last_view.map(|last| last * view.inverse());
            let step = motion.map(|m| camera_step(m, settings.radius));
            let jump = step.is_none_or(is_cut);
            let still = step.is_some_and(is_still);
            let changed = t
                .last
                .is_none_or(|(s, c)| history_key(&s) != history_key(settings) || c != *camera);
            let reset = t.reset || jump || changed || shape_changed;
            next_frames = if reset { 1 } else { t.frames + 1 };
            next_still = if reset || !still { 0 } else { t.still + 1 };
            let (rotation, shift) = frame_offsets(next_frames - 1, settings.samples);
            derived.params.temporal_rotation = rotation as f32;
            derived.params.temporal_shift = shift as f32;
            derived.params.temporal_reset = if reset { 1.0 } else { 0.0 };
            derived.params.temporal_cap = cap as f32;
            derived.params.motion_scale = motion_input.as_ref().map_or([0.0; 2], |m| m.1);
            derived.params.reprojection = motion
                .unwrap_or(DMat4::IDENTITY)
                .to_cols_array()
                .map(|v| v as f32);
        }
        if inputs
            .normals
            .as_ref()
            .is_some_and(|n| n.space == NormalSpace::World)
        {
            let Some(v) = view else {
                return Err(SaoError::InvalidCamera {
                    reason: "world-space normals need SaoNode::set_world_to_view before each prepare",
                });
            };
            // Normals transform with the inverse transpose (a view matrix
            // with scale or shear would otherwise bend them); the shader
            // renormalises.
            let m = glam::DMat3::from_mat4(v).inverse().transpose();
            derived.params.normal_to_view = DMat4::from_mat3(m).to_cols_array().map(|x| x as f32);
        }
        if !derived.params.is_finite() {
            return Err(SaoError::InvalidCamera {
                reason: "this camera, size and radius give constants outside f32's range",
            });
        }
        let resized = self.targets.shape != shape;
        let normals = inputs.normals.as_ref().map(|n| n.texture.clone());
        let second = inputs.second_layer.cloned();
        let same_inputs = self.bound.as_ref().is_some_and(|b| {
            b.depth == *depth
                && b.second == second
                && b.normals == normals
                && b.motion.as_ref() == motion_input.as_ref().map(|m| &m.0)
        });
        // Everything wgpu could refuse happens in error scopes, into locals:
        // the node's own state is replaced only once wgpu accepted it all.
        let mut blur = captured(device, || {
            self.blur.with_radius(device, settings.blur_radius)
        })?;
        // The variants this frame runs, compiled on first use (into the
        // passes' caches: a later failure leaves them compiled, nothing else).
        if settings.blur {
            blur.as_mut()
                .unwrap_or(&mut self.blur)
                .ensure(device, shape.bent)?;
        }
        if shape.level > 0 {
            self.upsample.ensure(device, shape.bent)?;
        }
        let temporal = settings.temporal.is_some();
        self.sample
            .support(device, normals.as_ref(), second.is_some(), temporal)?;
        self.sample.fix_samples(
            device,
            normals.as_ref(),
            second.is_some(),
            temporal.then_some(motion_input.is_some()),
            settings,
            shape.bent,
        )?;
        let (targets, bound) = captured(device, || {
            let targets = resized.then(|| Targets::new(device, shape));
            let bound = (resized || !same_inputs).then(|| {
                self.bind(
                    device,
                    targets.as_ref().unwrap_or(&self.targets),
                    depth,
                    second,
                    normals,
                    motion_input.map(|m| m.0),
                )
            });
            (targets, bound)
        })?;
        if let Some(blur) = blur {
            self.blur = blur;
        }
        if let Some(targets) = targets {
            self.targets = targets;
        }
        if let Some(bound) = bound {
            self.bound = Some(bound);
        }
        if settings.temporal.is_some() {
            let t = &mut self.history;
            t.parity = if next_frames == 1 { 0 } else { 1 - t.parity };
            t.frames = next_frames;
            t.still = next_still;
            t.last_view = view;
            t.last = Some((*settings, *camera));
            t.reset = false;
        } else {
            self.history = TemporalState::default();
        }
        let parity = self.history.parity;
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&derived.params));
        self.timestamp_period = queue.get_timestamp_period();
        let bound = self
            .bound
            .as_mut()
            .ok_or_else(|| SaoError::Wgpu("no bind groups after prepare".into()))?;
        bound.run_mips = derived.max_mip > 0;
        bound.parity = parity;
        bound.estimator = settings.estimator;
        bound.samples = settings.samples;
        bound.run_blur = settings.blur;
        Ok(())
    }

    /// Binds every pass to `t` and the inputs (each pass module chooses
    /// what it reads and writes).
    fn bind(
        &self,
        device: &wgpu::Device,
        t: &Targets,
        depth: &wgpu::Texture,
        second: Option<wgpu::Texture>,
        normals: Option<wgpu::Texture>,
        motion: Option<wgpu::Texture>,
    ) -> Bound {
        let r = Resources {
            device,
            uniform: &self.uniform,
            targets: t,
            unused_texture: &self.unused_texture,
            unused_storage: &self.unused_storage,
        };
        Bound {
            linear: self.linear.bind(&r, depth, second.as_ref()),
            mips: self.mip.bind(&r),
            sample: self.sample.bind(&r, normals.as_ref(), motion.as_ref()),
            blur: self.blur.bind(&r),
            upsample: self.upsample.bind(&r),
            compact: self.compact.as_ref().and_then(|(_, pass)| pass.bind(&r)),
            parity: 0,
            depth: depth.clone(),
            second,
            normals,
            motion,
            estimator: crate::Estimator::Reference,
            samples: 0,
            run_mips: false,
            run_blur: false,
        }
    }

    /// The passes the next `encode` records, in order.
    pub fn passes(&self) -> Vec<SaoPass> {
        SaoPass::ALL.into_iter().filter(|&p| self.runs(p)).collect()
    }

    /// Whether the next `encode` records `pass` (false before the first
    /// successful `prepare` and after a failed one).
    pub fn runs(&self, pass: SaoPass) -> bool {
        let Some(b) = self.bound.as_ref().filter(|_| !self.stale) else {
            return false;
        };
        match pass {
            SaoPass::MipPyramid => b.run_mips,
            SaoPass::BlurHorizontal | SaoPass::BlurVertical => b.run_blur,
            SaoPass::LinearDepth | SaoPass::Sampling => true,
            SaoPass::Upsample => b.upsample.is_some(),
            SaoPass::Output => b.compact.is_some(),
        }
    }

    /// Records the passes into `encoder`. Never allocates, never submits;
    /// records nothing before the first successful `prepare` or after a
    /// failed one (the output keeps the last good frame).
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
        if !self.runs(pass) {
            return;
        }
        let Some(b) = &self.bound else { return };
        if pass == SaoPass::Output {
            if let (Some((_, kernel)), Some(bound)) = (&self.compact, &b.compact) {
                let ts = self.timestamps.as_ref().map(|ts| ts.render_writes(pass));
                kernel.encode(encoder, bound, ts);
            }
            return;
        }
        let mut cpass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(pass.label()),
            timestamp_writes: self.timestamps.as_ref().map(|ts| ts.writes(pass)),
        });
        match pass {
            SaoPass::LinearDepth => self.linear.dispatch(&mut cpass, &b.linear),
            SaoPass::MipPyramid => self.mip.dispatch(&mut cpass, &b.mips),
            SaoPass::Sampling => {
                self.sample
                    .dispatch(&mut cpass, &b.sample, b.estimator, b.samples, b.parity)
            }
            SaoPass::BlurHorizontal => self.blur.dispatch(&mut cpass, &b.blur, 0),
            SaoPass::BlurVertical => self.blur.dispatch(&mut cpass, &b.blur, 1),
            SaoPass::Upsample => {
                if let Some(u) = &b.upsample {
                    self.upsample.dispatch(&mut cpass, u);
                }
            }
            SaoPass::Output => {}
        }
    }

    /// Copies the timestamps written so far to the node's readback buffer
    /// (no-op without timestamps). [`Self::encode`] calls it.
    pub fn resolve_timestamps(&self, encoder: &mut wgpu::CommandEncoder) {
        if let Some(ts) = &self.timestamps {
            ts.resolve(encoder, self.passes());
        }
    }

    /// The visibility texture: R32Float, the input's size, `.r` = visibility
    /// A in [0, 1] (1 = unoccluded, sky exactly 1). Not filterable without
    /// `Features::FLOAT32_FILTERABLE`: read it with `textureLoad`. Usages:
    /// `TEXTURE_BINDING | STORAGE_BINDING | COPY_SRC`. (Which pixels are
    /// geometry: [`Self::linear_depth`], sky = -1e30.)
    ///
    /// With a compact [`SaoDescriptor::output`] (R16Float, R8Unorm) it is
    /// that texture instead: `.r` = visibility, filterable, usages
    /// `TEXTURE_BINDING | RENDER_ATTACHMENT | COPY_SRC`.
    pub fn output(&self) -> &wgpu::TextureView {
        self.targets
            .compact
            .as_ref()
            .map_or(&self.targets.ao.output().view, |c| &c.view)
    }

    /// The bent normals, when [`SaoSettings::bent_normals`] is on (`None`
    /// otherwise: no texture is allocated). Rgba16Float, the input's size:
    /// `.xyz` = unit view-space bent normal (camera looks down -z, +y up,
    /// so a surface facing the camera has +z), the mean unoccluded
    /// direction; `.w` = 1 on geometry, 0 on sky (where `.xyz` = (0, 0, 1)).
    /// Usages: `TEXTURE_BINDING | STORAGE_BINDING | COPY_SRC`.
    pub fn bent_normals(&self) -> Option<&wgpu::TextureView> {
        self.targets.bent.as_ref().map(|c| &c.output().view)
    }

    /// The texture behind [`Self::bent_normals`].
    pub fn bent_normals_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.bent.as_ref().map(|c| &c.output().texture)
    }

    /// The texture behind [`Self::output`], e.g. for `copy_texture_to_buffer`.
    pub fn output_texture(&self) -> &wgpu::Texture {
        self.targets
            .compact
            .as_ref()
            .map_or(&self.targets.ao.output().texture, |c| &c.texture)
    }

    /// The z pyramid: R32Float, the input's size, [`Self::mip_levels`] levels,
    /// camera-space z (negative, world units; sky = -1e30). For debug views.
    pub fn linear_depth(&self) -> &wgpu::Texture {
        &self.targets.pyramid
    }

    /// The second depth layer's z pyramid, like [`Self::linear_depth`]
    /// (sky where nothing lies behind the first layer), when the last
    /// `prepare` was given [`crate::SaoInputs::second_layer`].
    pub fn second_linear_depth(&self) -> Option<&wgpu::Texture> {
        self.targets.second.as_ref().map(|p| &p.texture)
    }

    /// Levels in the z pyramid (1 = mip 0 only).
    pub fn mip_levels(&self) -> u32 {
        self.targets.shape.max_mip + 1
    }

    /// The size sampling and the blur ran at in the last `prepare`: the
    /// input's size at [`crate::Resolution::Full`], `floor(size / 2^level)`
    /// otherwise (see [`crate::Resolution::level`]).
    pub fn working_size(&self) -> (u32, u32) {
        self.targets.shape.work
    }

    /// Never waits: the GPU time of each pass of the latest frame the GPU
    /// has finished (usually a frame or two behind the one just submitted;
    /// [`SaoTimings::frame`] says which), or `Ok(None)` while none has
    /// finished and when the node was built without timestamps. Call after
    /// submitting the frame's encoder. Up to [`crate::TIMER_FRAMES_IN_FLIGHT`]
    /// frames wait to be read; with more in flight, a frame's timings are
    /// dropped rather than waited for. A benchmark that needs this very
    /// frame's timings waits for the GPU itself (`device.poll`), then calls
    /// this.
    pub fn read_timings(&self, device: &wgpu::Device) -> Result<Option<SaoTimings>, SaoError> {
        let Some(ts) = &self.timestamps else {
            return Ok(None);
        };
        ts.read(device, self.timestamp_period)
    }
}
