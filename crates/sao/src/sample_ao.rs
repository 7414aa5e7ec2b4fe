//! Pass 3 (`sample_ao.wgsl`). Reads the z pyramid (all levels) and, in its
//! normal-buffer variants, the engine's normals (view or world space,
//! single-sampled or multisampled and read at sample 0), and in its
//! two-layer variants the second depth layer's z pyramid, and in its
//! temporal variants the previous history (Rg32Uint) and the engine's motion
//! vectors; writes visibility as R32Float at the working level (`ao.work[0]`;
//! with temporal accumulation the accumulated one, and the next history:
//! the step of `temporal_step.wgsl` runs here, fused, not as a pass of its
//! own) and, in its bent-normal variants, the bent normals as Rgba16Float.

use crate::gpu::{Kernel, Slot, Variants, captured};
use crate::targets::{AO_FORMAT, BENT_FORMAT, HISTORY_FORMAT, Resources};
use crate::{Estimator, SamplingPattern, SaoError};

const FLAGS: [&str; 5] = [
    "USE_NORMAL_BUFFER",
    "ESTIMATOR",
    "BENT_NORMALS",
    "HORIZON",
    "MOTION_VECTORS",
];

/// Which inputs a set of variants is compiled for.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
struct Kind {
    /// The normal input is declared `texture_multisampled_2d<f32>`.
    multisampled_normals: bool,
    /// `TWO_LAYERS`: the second layer's pyramid is read.
    two_layers: bool,
    /// `TEMPORAL`: temporal accumulation fused in (history at bindings 6
    /// and 7, motion at 8).
    temporal: bool,
}

const SINGLE: Kind = Kind {
    multisampled_normals: false,
    two_layers: false,
    temporal: false,
};

impl Kind {
    /// The kind that reads `normals` (if any), a second layer or not, and
    /// accumulates over frames or not.
    fn of(normals: Option<&wgpu::Texture>, two_layers: bool, temporal: bool) -> Self {
        Self {
            multisampled_normals: normals.is_some_and(|n| n.sample_count() > 1),
            two_layers,
            temporal,
        }
    }
}

/// The sampling pass compiled once per (normal source, sum estimator, bent
/// normals, horizon estimator), all sharing one bind-group layout; the
/// variants for multisampled normal buffers and for a second depth layer
/// are compiled on the first `prepare` that is given one ([`Self::support`]),
/// so a node that never sees them compiles only the one-layer set.
pub(crate) struct SampleAo {
    sets: Vec<(Kind, Variants)>,
    pattern: SamplingPattern,
    /// The pipelines with `s` fixed (most recently used last).
    fixed: Vec<Fixed>,
}

/// The pass bound to one pyramid, normal input and output chain.
pub(crate) struct Bound {
    /// By history parity: parity p reads history p and writes the other;
    /// one group without temporal accumulation.
    groups: Vec<wgpu::BindGroup>,
    normals: bool,
    /// The engine's motion vectors are read (temporal accumulation only).
    motion: bool,
    kind: Kind,
    bent: bool,
    /// Invocations: one per 2x2 quad of the working size (deinterleaved:
    /// rounded up to two whole layers each way).
    size: (u32, u32),
}

/// How one [`Kind`] is compiled: its label, WGSL source, slots and base
/// override constants. With `multisampled_normals` the normal input is
/// declared `texture_multisampled_2d<f32>` (read at sample 0); with
/// `two_layers`, `TWO_LAYERS` is on and binding 5 is the second pyramid.
/// The rest is the same source.
struct Build {
    label: &'static str,
    source: String,
    slots: Vec<Slot>,
    base: Vec<(&'static str, f64)>,
}

fn build(kind: Kind, pattern: SamplingPattern) -> Build {
    let deinterleaved = f64::from(u8::from(pattern == SamplingPattern::Deinterleaved));
    let (label, normals) = match (kind.multisampled_normals, kind.two_layers) {
        (false, false) => ("sao sampling", Slot::Texture),
        (true, false) => (
            "sao sampling (multisampled normals)",
            Slot::TextureMultisampled,
        ),
        (false, true) => ("sao sampling (two layers)", Slot::Texture),
        (true, true) => (
            "sao sampling (two layers, multisampled normals)",
            Slot::TextureMultisampled,
        ),
    };
    let mut slots = vec![
        Slot::Uniform,
        Slot::Texture,
        normals,
        Slot::Storage(AO_FORMAT),
        Slot::Storage(BENT_FORMAT),
    ];
    let mut base = vec![("DEINTERLEAVED", deinterleaved)];
    let mut source = if kind.two_layers {
        base.push(("TWO_LAYERS", 1.0));
        sao_core::shaders::sample_ao_two_layers(kind.multisampled_normals)
    } else {
        // The one-layer source declares no binding 5.
        sao_core::shaders::sample_ao(kind.multisampled_normals)
    };
    if kind.two_layers || kind.temporal {
        // The second pyramid, or (one layer) a slot the shader never reads.
        slots.push(Slot::Texture);
    }
    if kind.temporal {
        slots.extend([
            Slot::TextureUint,
            Slot::Storage(HISTORY_FORMAT),
            Slot::Texture,
        ]);
        base.push(("TEMPORAL", 1.0));
        source = sao_core::shaders::sample_ao_temporal(&source);
    }
    Build {
        label,
        source,
        slots,
        base,
    }
}

/// One [`Kind`]'s set with `s` read from the uniform: it holds the bind-group
/// layout (only its all-off combination is compiled); dispatches use the
/// pipelines [`SampleAo::fix_samples`] compiles from it with `s` fixed.
fn variants(device: &wgpu::Device, kind: Kind, pattern: SamplingPattern) -> Variants {
    let b = build(kind, pattern);
    Variants::new(device, b.label, &b.source, &b.slots, &b.base, &FLAGS)
}

/// The flags (in [`FLAGS`] order) of a dispatch.
fn flags(normals: bool, estimator: Estimator, bent: bool, motion: bool) -> [bool; 5] {
    [
        normals,
        estimator == Estimator::Reference,
        bent,
        estimator == Estimator::Horizon,
        motion,
    ]
}

/// Sample-count pipelines kept (the most recently used); a settings sweep
/// over more counts compiles again when it comes back to an evicted one.
const FIXED_KEPT: usize = 4;

/// One flag combination of one [`Kind`] compiled with `SAMPLES` fixed.
struct Fixed {
    kind: Kind,
    on: [bool; 5],
    samples: u32,
    kernel: Kernel,
}

impl SampleAo {
    pub fn new(device: &wgpu::Device, pattern: SamplingPattern) -> Self {
        Self {
            sets: vec![(SINGLE, variants(device, SINGLE, pattern))],
            pattern,
            fixed: Vec::new(),
        }
    }

    /// Compiles (inside error scopes) the variants for these inputs when they
    /// are not built yet: multisampled `normals`, a second layer, temporal
    /// accumulation.
    pub fn support(
        &mut self,
        device: &wgpu::Device,
        normals: Option<&wgpu::Texture>,
        two_layers: bool,
        temporal: bool,
    ) -> Result<(), SaoError> {
        let kind = Kind::of(normals, two_layers, temporal);
        if !self.sets.iter().any(|(k, _)| *k == kind) {
            let set = captured(device, || variants(device, kind, self.pattern))?;
            self.sets.push((kind, set));
        }
        Ok(())
    }

    /// Compiles (inside an error scope) the pipeline for these inputs and
    /// settings (estimator, bent normals, motion vectors with `temporal`) with
    /// `settings.samples` fixed, when it is not built yet: its tap loop
    /// has a constant trip count. Call after [`Self::support`] for the same
    /// inputs.
    pub fn fix_samples(
        &mut self,
        device: &wgpu::Device,
        normals: Option<&wgpu::Texture>,
        two_layers: bool,
        temporal: Option<bool>,
        settings: &crate::SaoSettings,
        bent: bool,
    ) -> Result<(), SaoError> {
        let (estimator, samples) = (settings.estimator, settings.samples);
        let kind = Kind::of(normals, two_layers, temporal.is_some());
        let on = flags(
            normals.is_some(),
            estimator,
            bent,
            temporal.unwrap_or(false),
        );
        if let Some(i) = self
            .fixed
            .iter()
            .position(|f| f.kind == kind && f.on == on && f.samples == samples)
        {
            let used = self.fixed.remove(i);
            self.fixed.push(used);
            return Ok(());
        }
        let set = self.variants(kind);
        let kernel = captured(device, || {
            set.specialise(device, &[("SAMPLES", f64::from(samples))], &on)
        })?;
        if self.fixed.len() >= FIXED_KEPT {
            self.fixed.remove(0);
        }
        self.fixed.push(Fixed {
            kind,
            on,
            samples,
            kernel,
        });
        Ok(())
    }

    /// The variants for `kind` (built by [`Self::support`] before any bind
    /// group needs them; the one-layer set otherwise).
    fn variants(&self, kind: Kind) -> &Variants {
        self.sets
            .iter()
            .find(|(k, _)| *k == kind)
            .map_or(&self.sets[0].1, |(_, v)| v)
    }

    /// Binds the pyramid, `normals` (or the stand-in), the chain's first
    /// targets (`ao.work[0]`), with two layers the second layer's pyramid,
    /// and with a history both history targets (one group per parity) and
    /// `motion` (or the stand-in).
    pub fn bind(
        &self,
        r: &Resources<'_>,
        normals: Option<&wgpu::Texture>,
        motion: Option<&wgpu::Texture>,
    ) -> Bound {
        use wgpu::BindingResource as R;
        let t = r.targets;
        let normal_view = normals.map(|n| n.create_view(&Default::default()));
        let motion_view = motion.map(|m| m.create_view(&Default::default()));
        let kind = Kind::of(normals, t.second.is_some(), t.history.is_some());
        // Parity p reads history p and writes the other (one group without).
        let parities = if t.history.is_some() { 2 } else { 1 };
        let groups = (0..parities).map(|p| {
            let mut resources = vec![
                r.uniform(),
                R::TextureView(&t.pyramid_view),
                R::TextureView(normal_view.as_ref().unwrap_or(r.unused_texture)),
                R::TextureView(&t.ao.work[0].view),
                r.bent_write(0),
            ];
            if let Some(second) = &t.second {
                resources.push(R::TextureView(&second.view));
            }
            if let Some(history) = &t.history {
                if t.second.is_none() {
                    resources.push(R::TextureView(r.unused_texture));
                }
                resources.extend([
                    R::TextureView(&history[p].view),
                    R::TextureView(&history[1 - p].view),
                    R::TextureView(motion_view.as_ref().unwrap_or(r.unused_texture)),
                ]);
            }
            self.variants(kind).bind(r.device, &resources)
        });
        let groups = groups.collect();
        let (w, h) = t.shape.work;
        let quads = (w.div_ceil(2), h.div_ceil(2));
        let size = match self.pattern {
            SamplingPattern::Hashed => quads,
            // Four layers of every other quad, two side by side each way.
            SamplingPattern::Deinterleaved => (2 * quads.0.div_ceil(2), 2 * quads.1.div_ceil(2)),
        };
        Bound {
            groups,
            normals: normals.is_some(),
            motion: motion.is_some() && kind.temporal,
            kind,
            bent: t.shape.bent,
            size,
        }
    }

    /// The variant for the bound inputs, `estimator` and `samples`: the one
    /// with `samples` fixed when [`Self::fix_samples`] built it, else the one
    /// that reads the count from the uniform (same result).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        b: &Bound,
        estimator: Estimator,
        samples: u32,
        parity: usize,
    ) {
        let on = flags(b.normals, estimator, b.bent, b.motion);
        let kernel = self
            .fixed
            .iter()
            .find(|f| f.kind == b.kind && f.on == on && f.samples == samples)
            .map_or_else(|| self.variants(b.kind).get(&on), |f| Some(&f.kernel));
        debug_assert!(
            kernel.is_some(),
            "prepare compiles every variant encode runs"
        );
        if let Some(kernel) = kernel {
            kernel.dispatch(pass, &b.groups[parity % b.groups.len()], b.size.0, b.size.1);
        }
    }
}
