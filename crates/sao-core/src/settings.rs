//! The public settings ([`SaoSettings`]) and their validation. The GPU never
//! sees this struct: `uniforms.rs` turns it into the private uniform block.

use crate::SettingsError;

/// Which published obscurance estimator the sampling pass evaluates.
///
/// Both are evaluated with tap vectors measured in units of the radius `r`, so
/// a scene scaled by any factor (with `radius` scaled alike) gives the same
/// picture; at `r = 1` world unit both equal the published formulas.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Estimator {
    /// The paper's equation: `A = max(0, 1 - 2σ/s Σ max(0, v·n + z_C β) / (v·v + ε))^k`.
    /// No falloff: taps anywhere in the disk count fully.
    Paper,
    /// The authors' reference shader (default): each tap is weighted by
    /// `(r² - v·v)³`, so occlusion falls smoothly to zero at the radius, and
    /// `A = max(0, 1 - 5σ/s Σ f³ max(0, v·n - β) / (v·v + ε))^k`. Default because it is
    /// bounded at `r` (matches a ray-traced reference with the same falloff) and
    /// is what the authors shipped.
    #[default]
    Reference,
    /// Derived from the truth's definition instead of a sum of taps: the
    /// cosine-weighted visible arc of each of `S = ceil(s / 6)` slices of the
    /// disk (Jimenez et al. 2016, "Practical Real-Time Strategies for
    /// Accurate Indirect Occlusion"), bounded on each side by the highest
    /// horizon among 3 taps (mip-pyramid reads, as for the spiral), each
    /// tap's elevation faded by the reference falloff `(1 - |v|²/r²)³` and
    /// the thickness weight. `A = max(0, 1 - σ (1 - V))^k` with V the
    /// visible fraction; an open plane gives exactly 1 at any tilt. Taps per
    /// pixel: `6 S` (12 at s = 11). `epsilon` is unused.
    Horizon,
}

/// How a tap's two estimator terms combine when the node reads a second
/// depth layer (`sao::SaoInputs::second_layer`): the term of the point the
/// first layer holds at the tap and that of the point the second layer holds
/// behind it (the same pixel, the nearest surface at least
/// [`SaoSettings::layer_separation`] behind). Without a second layer both
/// rules give the one-layer result exactly. The sum estimators
/// ([`Estimator::Reference`], [`Estimator::Paper`]) use it;
/// [`Estimator::Horizon`] always takes, per step, the higher of the two
/// layers' horizons.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub enum LayerCombine {
    /// The larger of the two terms: a tap counts its nearer or its hidden
    /// occluder, never both (never lighter than either layer alone, never
    /// darker than [`LayerCombine::Sum`]).
    Max,
    /// Their sum (default): both occluders count, as the truth's rays see a
    /// hidden surface that the first layer's point does not block.
    #[default]
    Sum,
}

/// At which resolution sampling and the blur run. The linear-depth pass always
/// reads the full-resolution depth, the pyramid is built from it by point
/// sampling (depth-preserving), and a joint bilateral upsample writes the
/// full-resolution output, so edges stay sharp.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub enum Resolution {
    /// Every pixel (default). No upsample pass.
    #[default]
    Full,
    /// Sampling and blur on pyramid level 1: `floor(w / 2) x floor(h / 2)` texels.
    Half,
    /// Sampling and blur on pyramid level 2: `floor(w / 4) x floor(h / 4)` texels.
    Quarter,
}

impl Resolution {
    /// Every resolution, finest first.
    pub const ALL: [Resolution; 3] = [Self::Full, Self::Half, Self::Quarter];

    /// The pyramid level sampling runs on: 0, 1 or 2. For inputs too small
    /// to have that level at least 2 texels wide, the node uses the largest
    /// level that is (so a 3x3 input runs at full resolution).
    pub fn level(self) -> u32 {
        match self {
            Self::Full => 0,
            Self::Half => 1,
            Self::Quarter => 2,
        }
    }
}

/// A named set of settings. [`SaoSettings::preset`] builds one;
/// [`SaoSettings::quality`] tells which preset a settings value matches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quality {
    /// 6 taps, blur radius 2: the cheapest picture that still reads as AO.
    Low,
    /// 11 taps (the paper's count; the default), blur radius 2, stride 1,
    /// the calibrated constants ([`CALIBRATED`]). The reference's blur
    /// (radius 4, stride 2) is farther from the ray-traced truth (courtyard at
    /// 640x360: RMSE 0.072 with it, 0.064 with radius 2 stride 1, at less
    /// cost); see the README's accuracy section. Every preset but
    /// [`Quality::Authors`] uses the calibrated constants.
    Medium,
    /// 20 taps, blur radius 2, stride 1.
    High,
    /// 40 taps, blur radius 2, stride 1.
    Ultra,
    /// [`Quality::Medium`] with the original authors' constants ([`AUTHORS`]:
    /// intensity 1, contrast 1, infinitely thick surfaces) instead of the
    /// calibrated ones: the look this crate had before calibration.
    Authors,
    /// Anything else: the fields were set by hand.
    Custom,
}

/// Everything that tunes the effect. Every field is validated by
/// `sao::SaoNode::prepare`; a value out of range gives
/// [`SettingsError::InvalidSetting`] naming the field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SaoSettings {
    /// World-space sampling radius `r`, in the same units as the camera's near
    /// and far planes. Default 1.0; 1e-15..=1e15 (its square and reciprocal stay normal f32).
    pub radius: f32,
    /// Taps per pixel `s`. Default 11; 1..=99.
    pub samples: u32,
    /// Spiral turns `τ`. `None` (default) takes the minimum-discrepancy table
    /// entry for `samples` ([`spiral_turns_for`]); `Some(t)`: 1..=1000.
    pub spiral_turns: Option<u32>,
    /// Intensity `σ`. Default 0.25 (calibrated, [`CALIBRATED`]; the authors
    /// used 1); finite, 0..=100.
    pub intensity: f32,
    /// Bias `β` against self-occlusion, dimensionless. Reference estimator: in
    /// units of `r` (subtracted from `v·n / r`); paper estimator: multiplies the
    /// view depth, as in the paper. Default 0.01; finite, 0..1. The node adds
    /// a precision term on top: the input depth format's rounding error at the
    /// pixel's depth (and the normal tilt it causes), so quantization steps are
    /// never taken for occluders.
    pub bias: f32,
    /// Contrast exponent `k`. Default 1.25 (calibrated, [`CALIBRATED`]; the
    /// authors used 1); finite, 0.1..=10.
    pub contrast: f32,
    /// `ε` in the estimator's denominator, as a fraction of `r²` (the
    /// radius-relative form, so no world unit is baked in). Default 0.01; finite, 1e-6..=1.
    pub epsilon: f32,
    /// `log2 q`: taps at a screen distance `h` read mip `floor(log2 h) - log2 q`.
    /// Default 3 (the reference); 3..=5.
    pub log2_q: u32,
    /// Highest mip level the pyramid may have (the reference uses 5). Fewer are
    /// built when the largest possible disk does not reach them. Default 5; 0..=12.
    pub max_mip_level: u32,
    /// Read taps from the mip pyramid (the point of SAO). `false` reads every
    /// tap from mip 0 and records no pyramid pass: the naive baseline.
    /// Default true.
    pub mip_pyramid: bool,
    /// Which estimator to evaluate. Default [`Estimator::Reference`].
    pub estimator: Estimator,
    /// Run the two bilateral reconstruction passes. `false` records neither.
    /// Default true.
    pub blur: bool,
    /// Blur taps on each side of the centre, `R`. Default 2 (the reference
    /// uses 4 with stride 2: against the ray-traced truth that 17-pixel
    /// footprint smears contact shadows; see [`Quality::Medium`]); 1..=15.
    /// The blur passes are compiled for it: a new value recompiles their
    /// pipelines in the next `prepare` (a constant tap count runs faster).
    pub blur_radius: u32,
    /// Pixels between blur taps. Default 1 (the reference uses 2; 3 leaves a
    /// faint checkerboard); 1..=8.
    pub blur_stride: u32,
    /// How strongly the blur stops at depth edges (reference `EDGE_SHARPNESS`).
    /// Default 1.0; finite, 0..=100 (0 ignores depth).
    pub edge_sharpness: f32,
    /// Where sampling and the blur run. Default [`Resolution::Full`].
    pub resolution: Resolution,
    /// Also write the bent normal (the mean unoccluded direction) to
    /// `sao::SaoNode::bent_normals`. Default false: no bent-normal
    /// texture is allocated and no pass writes one. Its lean comes from the
    /// sum estimators' taps at unit intensity (any `intensity` > 0 bends
    /// alike: σ is calibrated for visibility, not for the lean).
    pub bent_normals: bool,
    /// How thick a depth-buffer surface is assumed to be, in units of the
    /// radius `r`. A tap lying `d` in front of the receiver along the view
    /// axis (toward the camera) counts fully up to `d = t r`, fades linearly
    /// and counts nothing from `d = 2 t r` on: a thin curtain or post far in
    /// front of a wall darkens it less. `None`: infinitely thick (the
    /// authors' estimator). Since taps beyond `r` add nothing, values of 1 or
    /// more change nothing. Default: the calibrated value ([`CALIBRATED`]);
    /// `Some(t)`: finite, 0.01..=1000.
    pub thickness: Option<f32>,
    /// Temporal accumulation: `Some(n)` blends each frame's visibility into a
    /// per-pixel running mean of up to `n` frames (then an exponential
    /// average with weight 1 / n), reprojected with the camera's motion
    /// (`sao::SaoNode::set_world_to_view` before every `prepare`), with
    /// the spiral turned and its radii shifted every frame so a still view
    /// converges toward `n x samples` taps. Where the reprojected depth
    /// disagrees (a surface uncovered this frame) or the pixel comes from
    /// off-screen, the history is dropped for that pixel. It is reset on a
    /// resize, a settings or projection change, a camera jump (see
    /// `sao::SaoNode::set_world_to_view`) and `sao::SaoNode::reset_history`.
    /// Only the camera's motion is known: objects that move on their own
    /// leave trails until rejected or reset. Bent normals are per frame (not
    /// accumulated). Default `None`: off, no history is allocated and no
    /// pass recorded, results identical to a node without it. `Some(n)`: 2..=256.
    pub temporal: Option<u32>,
    /// The second depth layer's separation `Δ`, in units of the radius `r`:
    /// the engine's peel pass keeps, per pixel, the nearest surface whose
    /// view depth is at least `Δ` behind the first layer's (get it in world
    /// units from [`Self::layer_separation_world`]). Only used when a second
    /// layer is given. Default 0.25 (calibrated, [`CALIBRATED_TWO_LAYER`]);
    /// finite, 0.01..=10.
    pub layer_separation: f32,
    /// How each tap combines its first- and second-layer terms (the sum
    /// estimators; the horizon estimator takes the higher horizon). Only used
    /// when a second layer is given. Default [`LayerCombine::Sum`]
    /// (calibrated, [`CALIBRATED_TWO_LAYER`]).
    pub layer_combine: LayerCombine,
}

/// The estimator's free constants fitted to the ray-traced truth (reference
/// falloff) by `cargo bench --bench sweep -- --calibrate` (see the README's
/// calibration table): what [`SaoSettings::default`] and every preset except
/// [`Quality::Authors`] use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// Estimator.
    pub estimator: Estimator,
    /// Intensity `σ`.
    pub intensity: f32,
    /// Contrast `k`.
    pub contrast: f32,
    /// Thickness in units of `r` (`None`: infinitely thick).
    pub thickness: Option<f32>,
}

/// The calibrated constants (see [`Calibration`]): the reference estimator
/// with `σ = 0.25`, `k = 1.25`, infinitely thick surfaces. Fitted by
/// `cargo bench --bench sweep -- --calibrate --out docs/calibration` (2026-12-15,
/// llvmpipe; docs/calibration/calibration.md): over a grid of 20 intensities
/// (0.05..=1), 6 contrasts (0.5..=1.5) and 5 thicknesses (0.1 r to
/// infinite), the lowest mean RMSE against
/// the ray-traced truth on the training scenes (courtyard, box_on_plane,
/// sphere_on_plane, crease, fence, dragon_res3) at 640x360, s = 11: 0.0311,
/// against 0.0824 for the authors' constants; held out (inside_corner,
/// thin_wall, the medical body, the Japanese garden, Sponza's curtains) 0.0908.
/// No finite thickness came closer; the horizon estimator, fitted on the
/// same training scenes ([`CALIBRATED_HORIZON`]), is closer there but
/// farther held out, and the form is chosen on the held-out scenes.
pub const CALIBRATED: Calibration = Calibration {
    estimator: Estimator::Reference,
    intensity: 0.25,
    contrast: 1.25,
    thickness: None,
};

/// The horizon estimator's own calibrated constants (`σ = 2`, `k = 2`,
/// infinitely thick), fitted in the same run as [`CALIBRATED`] over its own
/// grid (σ 1..=4, k 1..=2.5): mean RMSE against the truth 0.0269 on the
/// training scenes (the reference form: 0.0311), 0.0947 held out (0.0908),
/// so the reference form is the default. Apply them with
/// [`Calibration::apply`] when selecting [`Estimator::Horizon`], which is
/// too light with the reference estimator's constants.
pub const CALIBRATED_HORIZON: Calibration = Calibration {
    estimator: Estimator::Horizon,
    intensity: 2.0,
    contrast: 2.0,
    thickness: None,
};

impl Calibration {
    /// `settings` with this estimator and these constants (everything else kept).
    pub fn apply(self, settings: SaoSettings) -> SaoSettings {
        SaoSettings {
            estimator: self.estimator,
            intensity: self.intensity,
            contrast: self.contrast,
            thickness: self.thickness,
            ..settings
        }
    }
}

/// The constants fitted for the node with a second depth layer: a
/// [`Calibration`] plus the combine rule and the separation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoLayerCalibration {
    /// Estimator, intensity, contrast, thickness.
    pub constants: Calibration,
    /// How each tap combines its two layers' terms.
    pub combine: LayerCombine,
    /// The second layer's separation Δ, units of r.
    pub separation: f32,
}

impl TwoLayerCalibration {
    /// `settings` with these constants, combine rule and separation
    /// (everything else kept).
    pub fn apply(self, settings: SaoSettings) -> SaoSettings {
        SaoSettings {
            layer_combine: self.combine,
            layer_separation: self.separation,
            ..self.constants.apply(settings)
        }
    }
}

/// The two-layer calibration: the reference estimator, `σ = 0.25`, `k = 1.25`,
/// infinitely thick, the two terms summed, `Δ = 0.25 r`: what
/// [`SaoSettings::default`] uses when a second layer is given. Fitted by
/// `cargo bench --bench sweep -- --calibrate` with a two-layer grid (2026-12-21,
/// llvmpipe; docs/calibration/two_layers/calibration.md): over the sum and max
/// rules, Δ in {0.1, 0.25, 0.5} r, σ in 0.1..=0.6 and k in {0.85, 1, 1.25,
/// 1.5}, the lowest mean RMSE against the truth on the same training scenes
/// as [`CALIBRATED`]: 0.0286 (one layer: 0.0311); held out 0.0751 (one layer:
/// 0.0908; the medical body 0.110 against 0.167). The same σ and k as one
/// layer, so a node with and without a second layer needs no other settings.
pub const CALIBRATED_TWO_LAYER: TwoLayerCalibration = TwoLayerCalibration {
    constants: CALIBRATED,
    combine: LayerCombine::Sum,
    separation: 0.25,
};

/// The original authors' constants (`σ = 1`, `k = 1`, infinitely thick):
/// their look, about twice too dark in creases against the ray-traced truth.
pub const AUTHORS: Calibration = Calibration {
    estimator: Estimator::Reference,
    intensity: 1.0,
    contrast: 1.0,
    thickness: None,
};

impl Default for SaoSettings {
    fn default() -> Self {
        Self::preset(Quality::Medium)
    }
}

/// The minimum-discrepancy spiral turns for `s` taps (G3D's table; 5779 above 99).
pub fn spiral_turns_for(samples: u32) -> u32 {
    const TAU: [u8; 100] = [
        1, 1, 1, 2, 3, 2, 5, 2, 3, 2, 3, 3, 5, 5, 3, 4, 7, 5, 5, 7, 9, 8, 5, 5, 7, 7, 7, 8, 5, 8,
        11, 12, 7, 10, 13, 8, 11, 8, 7, 14, 11, 11, 13, 12, 13, 19, 17, 13, 11, 18, 19, 11, 11, 14,
        17, 21, 15, 16, 17, 18, 13, 17, 11, 17, 19, 18, 25, 18, 19, 19, 29, 21, 19, 27, 31, 29, 21,
        18, 17, 29, 31, 31, 23, 18, 25, 26, 25, 23, 19, 34, 19, 27, 21, 25, 39, 29, 17, 21, 27, 29,
    ];
    TAU.get(samples as usize).map_or(5779, |&t| u32::from(t))
}

impl SaoSettings {
    /// The settings of a named preset. `Quality::Custom` gives the defaults.
    pub fn preset(quality: Quality) -> Self {
        let (samples, blur_radius, blur_stride) = match quality {
            Quality::Low => (6, 2, 2),
            Quality::Medium | Quality::Custom | Quality::Authors => (11, 2, 1),
            Quality::High => (20, 2, 1),
            Quality::Ultra => (40, 2, 1),
        };
        let constants = if quality == Quality::Authors {
            AUTHORS
        } else {
            CALIBRATED
        };
        Self {
            radius: 1.0,
            samples,
            spiral_turns: None,
            intensity: constants.intensity,
            bias: 0.01,
            contrast: constants.contrast,
            epsilon: 0.01,
            log2_q: 3,
            max_mip_level: 5,
            mip_pyramid: true,
            estimator: constants.estimator,
            blur: true,
            blur_radius,
            blur_stride,
            edge_sharpness: 1.0,
            resolution: Resolution::Full,
            bent_normals: false,
            thickness: constants.thickness,
            temporal: None,
            layer_separation: CALIBRATED_TWO_LAYER.separation,
            layer_combine: CALIBRATED_TWO_LAYER.combine,
        }
    }

    /// [`Self::layer_separation`] in world units of view depth (`Δ r`): what
    /// a peel pass compares view depths against, so the second layer it
    /// renders is the one these settings describe.
    pub fn layer_separation_world(&self) -> f32 {
        self.layer_separation * self.radius
    }

    /// Which preset these settings are, ignoring `radius` (a scene property);
    /// [`Quality::Custom`] if none.
    pub fn quality(&self) -> Quality {
        [
            Quality::Low,
            Quality::Medium,
            Quality::High,
            Quality::Ultra,
            Quality::Authors,
        ]
        .into_iter()
        .find(|&q| {
            Self {
                radius: self.radius,
                ..Self::preset(q)
            } == *self
        })
        .unwrap_or(Quality::Custom)
    }

    /// The spiral turns actually used: the explicit value or the table's.
    pub fn turns(&self) -> u32 {
        self.spiral_turns
            .unwrap_or_else(|| spiral_turns_for(self.samples))
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        fn float(
            name: &'static str,
            v: f32,
            lo: f32,
            hi: f32,
            lo_open: bool,
            valid: &'static str,
        ) -> Result<(), SettingsError> {
            let ok = v.is_finite() && v <= hi && if lo_open { v > lo } else { v >= lo };
            if ok {
                Ok(())
            } else {
                Err(SettingsError::InvalidSetting {
                    name,
                    value: f64::from(v),
                    valid,
                })
            }
        }
        fn int(
            name: &'static str,
            v: u32,
            lo: u32,
            hi: u32,
            valid: &'static str,
        ) -> Result<(), SettingsError> {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(SettingsError::InvalidSetting {
                    name,
                    value: f64::from(v),
                    valid,
                })
            }
        }
        float("radius", self.radius, 1e-15, 1e15, false, "1e-15..=1e15")?;
        int("samples", self.samples, 1, 99, "1..=99")?;
        if let Some(t) = self.spiral_turns {
            int("spiral_turns", t, 1, 1000, "1..=1000")?;
        }
        float("intensity", self.intensity, 0.0, 100.0, false, "0..=100")?;
        float("bias", self.bias, 0.0, 1.0, false, "0..1")?;
        if self.bias >= 1.0 {
            return Err(SettingsError::InvalidSetting {
                name: "bias",
                value: f64::from(self.bias),
                valid: "0..1",
            });
        }
        float("contrast", self.contrast, 0.1, 10.0, false, "0.1..=10")?;
        float("epsilon", self.epsilon, 1e-6, 1.0, false, "1e-6..=1")?;
        int("log2_q", self.log2_q, 3, 5, "3..=5")?;
        int("max_mip_level", self.max_mip_level, 0, 12, "0..=12")?;
        int("blur_radius", self.blur_radius, 1, 15, "1..=15")?;
        int("blur_stride", self.blur_stride, 1, 8, "1..=8")?;
        float(
            "edge_sharpness",
            self.edge_sharpness,
            0.0,
            100.0,
            false,
            "0..=100",
        )?;
        if let Some(t) = self.thickness {
            float("thickness", t, 0.01, 1000.0, false, "0.01..=1000")?;
        }
        if let Some(n) = self.temporal {
            int("temporal", n, 2, 256, "2..=256")?;
        }
        float(
            "layer_separation",
            self.layer_separation,
            0.01,
            10.0,
            false,
            "0.01..=10",
        )?;
        Ok(())
    }
}
