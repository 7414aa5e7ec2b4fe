//! What the harness is asked to run: the sweep's configuration (its
//! presets [`SweepConfig::full`], `quick`, `tiny`), one case of it, and the
//! vertex AO group's settings. Plain data, recorded in the report.

use sao::Resolution;
use serde::Serialize;

/// What to sweep and how hard to measure.
#[derive(Clone, Debug, Serialize)]
pub struct SweepConfig {
    /// Procedural scene names (`courtyard`, `box_on_plane`, ...) or glTF paths.
    /// The first is the scene of the radius, resolution, blur and precision groups.
    pub scenes: Vec<String>,
    /// Size at which errors (and the time of the error cases) are measured.
    pub accuracy_size: (u32, u32),
    /// Scenes whose frontier is also measured at [`SweepConfig::large_size`]
    /// (group `frontier_large`).
    pub large_scenes: Vec<String>,
    /// The larger accuracy size.
    pub large_size: (u32, u32),
    /// Size of the radius sweep (the paper's claim is made at 1920x1080).
    pub timing_size: (u32, u32),
    /// Sizes of the resolution group.
    pub resolutions: Vec<(u32, u32)>,
    /// Sample counts of the frontier group.
    pub samples: Vec<u32>,
    /// Disk radii in pixels (at the scene's median depth) of the radius group.
    pub radii_px: Vec<f32>,
    /// (blur radius R, stride) pairs of the blur group.
    pub blurs: Vec<(u32, u32)>,
    /// Depth formats of the precision group.
    #[serde(serialize_with = "ser_debug_list")]
    pub depth_formats: Vec<wgpu::TextureFormat>,
    /// Timed runs per case (after the warm-up).
    pub runs: usize,
    /// Untimed runs before them.
    pub warmup: usize,
    /// Stratified taps of the converged screen-space reference (radial, angular).
    pub reference_steps: (u32, u32),
    /// Rays per pixel of the ray-traced reference.
    pub rays: u32,
    /// Sample counts of the horizon group (every scene, blur on; the
    /// estimator reads 6 taps a slice).
    pub horizon_samples: Vec<u32>,
    /// Thickness values (units of r, `None`: infinite) of the thickness group,
    /// run on every scene at the default taps.
    pub thicknesses: Vec<Option<f32>>,
    /// Half sides (m) of the square ground of the coverage group, seen from
    /// 10 m straight above: the rest of the view is sky.
    pub ground_halves: Vec<f32>,
    /// The vertex AO group (its own scenes; run after the SAO cases).
    pub vertex_ao: VertexAoConfig,
}

impl SweepConfig {
    /// The full sweep of the issue: every axis, the shared scenes, 1080p timings.
    pub fn full(shared_scenes: &str) -> Self {
        let shared = |p: &str| format!("{shared_scenes}/{p}");
        Self {
            scenes: vec![
                "courtyard".into(),
                "box_on_plane".into(),
                shared("medical/hra_vh_male_organs.glb"),
                shared("real/japanese-bridge-garden_plain.glb"),
                shared("real/sponza_curtains_notex.gltf"),
                shared("classic/dragon_res3.glb"),
            ],
            accuracy_size: (640, 360),
            large_scenes: vec![
                "courtyard".into(),
                shared("real/japanese-bridge-garden_plain.glb"),
            ],
            large_size: (1280, 720),
            timing_size: (1920, 1080),
            resolutions: vec![(640, 360), (1280, 720), (1920, 1080), (3840, 2160)],
            samples: vec![3, 5, 8, 11, 16, 24, 32, 48, 64],
            radii_px: vec![16.0, 32.0, 64.0, 128.0, 256.0, 512.0],
            blurs: vec![(2, 1), (4, 1), (6, 1), (2, 2), (4, 2), (4, 3)],
            depth_formats: vec![
                wgpu::TextureFormat::Depth16Unorm,
                wgpu::TextureFormat::Depth24Plus,
                wgpu::TextureFormat::Depth32Float,
            ],
            runs: 7,
            warmup: 2,
            reference_steps: (32, 64),
            rays: 256,
            thicknesses: vec![None, Some(0.5), Some(0.25), Some(0.1)],
            horizon_samples: vec![6, 12, 24, 48],
            ground_halves: vec![30.0, 7.0, 5.0, 3.5, 2.5, 1.5],
            vertex_ao: VertexAoConfig {
                scenes: vec![
                    shared("classic/dragon_res4.glb"),
                    shared("classic/dragon_res3.glb"),
                    shared("medical/hra_vh_male_organs.glb"),
                ],
                ..Default::default()
            },
        }
    }

    /// A sweep that finishes in a few minutes on lavapipe: two procedural
    /// scenes, fewer values per axis, 640x360 timings.
    pub fn quick() -> Self {
        Self {
            scenes: vec!["courtyard".into(), "box_on_plane".into()],
            accuracy_size: (320, 180),
            large_scenes: vec!["courtyard".into()],
            large_size: (640, 360),
            timing_size: (640, 360),
            resolutions: vec![(320, 180), (640, 360), (1280, 720)],
            samples: vec![3, 6, 11, 24, 48],
            radii_px: vec![16.0, 64.0, 256.0],
            blurs: vec![(2, 1), (4, 1), (4, 2)],
            depth_formats: vec![
                wgpu::TextureFormat::Depth16Unorm,
                wgpu::TextureFormat::Depth32Float,
            ],
            runs: 3,
            warmup: 1,
            reference_steps: (16, 32),
            rays: 32,
            thicknesses: vec![None, Some(0.25)],
            horizon_samples: vec![6, 12],
            ground_halves: vec![30.0, 4.0, 2.0],
            vertex_ao: VertexAoConfig {
                scenes: vec!["courtyard".into()],
                limit_s: 30.0,
                ..Default::default()
            },
        }
    }

    /// The smallest sweep that still exercises every group (the CI test).
    pub fn tiny() -> Self {
        Self {
            scenes: vec!["box_on_plane".into()],
            accuracy_size: (64, 36),
            large_scenes: vec!["box_on_plane".into()],
            large_size: (96, 54),
            timing_size: (64, 36),
            resolutions: vec![(32, 18), (64, 36)],
            samples: vec![3, 11],
            radii_px: vec![4.0, 16.0],
            blurs: vec![(4, 1)],
            depth_formats: vec![wgpu::TextureFormat::Depth16Unorm],
            runs: 2,
            warmup: 1,
            reference_steps: (8, 16),
            rays: 8,
            thicknesses: vec![None, Some(0.25)],
            horizon_samples: vec![6],
            ground_halves: vec![30.0, 2.0],
            vertex_ao: VertexAoConfig {
                scenes: vec!["box_on_plane".into()],
                runs: 2,
                limit_s: 10.0,
                ..Default::default()
            },
        }
    }
}

/// Where normals come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Normals {
    /// Reconstructed from depth by the node.
    FromDepth,
    /// The prepass's view-space normal buffer.
    Buffer,
}

/// One configuration to render, time and (optionally) score.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    /// Which sweep it belongs to: frontier, radius, resolution, blur, precision.
    pub group: &'static str,
    /// Scene name or path.
    pub scene: String,
    /// Render width.
    pub width: u32,
    /// Render height.
    pub height: u32,
    /// Taps per pixel.
    pub samples: u32,
    /// Radius in world units; `None`: the scene's own radius. Resolved in the report.
    pub radius: Option<f32>,
    /// Wanted disk radius in pixels at the scene's median depth (radius group).
    pub radius_px: Option<f32>,
    /// Mip pyramid on (off: every tap from mip 0, the naive variant).
    pub pyramid: bool,
    /// Bilateral reconstruction on.
    pub blur: bool,
    /// Blur taps each side, R.
    pub blur_radius: u32,
    /// Blur stride.
    pub blur_stride: u32,
    /// Normal source.
    pub normals: Normals,
    /// The prepass depth format.
    #[serde(serialize_with = "ser_debug")]
    pub depth_format: wgpu::TextureFormat,
    /// Far plane at infinity (otherwise the scene's far distance).
    pub infinite_far: bool,
    /// Score against the references.
    pub accuracy: bool,
    /// Where sampling and the blur run.
    #[serde(serialize_with = "ser_debug")]
    pub resolution: Resolution,
    /// Bent normals written too.
    pub bent_normals: bool,
    /// Assumed surface thickness in units of r (`None`: infinitely thick).
    pub thickness: Option<f32>,
    /// The original authors' constants ([`sao::AUTHORS`]) instead of the
    /// calibrated ones.
    pub authors: bool,
    /// The estimator; [`sao::Estimator::Horizon`] runs with its own
    /// calibrated constants ([`sao::CALIBRATED_HORIZON`]).
    #[serde(serialize_with = "ser_debug")]
    pub estimator: sao::Estimator,
}

/// Serializes by `Debug` (wgpu and sao enums have no serde).
pub fn ser_debug_list<T: std::fmt::Debug, S: serde::Serializer>(
    v: &[T],
    s: S,
) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|x| format!("{x:?}")))
}

/// Serializes by `Debug` (wgpu and sao enums have no serde).
pub fn ser_debug<T: std::fmt::Debug, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&format!("{v:?}"))
}

/// The group's settings (part of [`SweepConfig`]).
#[derive(Clone, Debug, Serialize)]
pub struct VertexAoConfig {
    /// Procedural scene names or glTF paths.
    pub scenes: Vec<String>,
    /// Passes per computation (1..=16).
    pub passes: u32,
    /// Timed runs per measurement at most (fewer where one more run like the
    /// last would take the measurement past the limit; at least 1 when it is
    /// run at all).
    pub runs: usize,
    /// Seconds: a measurement estimated to take longer is extrapolated, not run.
    pub limit_s: f64,
    /// Evenly spaced receivers of the error check and the CPU estimates.
    pub check_receivers: usize,
    /// Descent factor of the hierarchical sum.
    pub descend: f32,
}

impl Default for VertexAoConfig {
    /// No scenes; 2 passes, 3 runs, a 120 s limit, 200 receivers, descend 4.
    fn default() -> Self {
        Self {
            scenes: Vec::new(),
            passes: 2,
            runs: 3,
            limit_s: 120.0,
            check_receivers: 200,
            descend: 4.0,
        }
    }
}

/// Which sum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sum {
    /// Every emitter for every receiver (`Tree::flat`, `Method::Exact`).
    Exact,
    /// The tree (`Tree::build`, `Method::Hierarchical`).
    Hierarchical,
}

/// Where it runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Device {
    /// `cpu::compute_with`, rayon on all cores.
    Cpu,
    /// `GpuVertexAo::compute_with` on the sweep's device.
    Gpu,
}

impl std::fmt::Display for Sum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Exact => "exact",
            Self::Hierarchical => "hierarchical",
        })
    }
}

impl std::fmt::Display for Device {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Cpu => "CPU",
            Self::Gpu => "GPU",
        })
    }
}
