//! Settings and the multi-pass logic shared by the CPU and GPU sums: pass k ≥ 2
//! weights each emitter by its pass k-1 accessibility; the result is the last
//! pass or the mean of the last two.

use crate::{Error, ShadowForm, Tree, VertexAo};
use glam::Vec3;

/// How the passes are combined.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Combine {
    /// The last pass alone.
    Last,
    /// The mean of the last two passes (accessibility; bent normals summed and
    /// normalized). With one pass, that pass. Default: pass 1 is too dark and
    /// pass 2 too light, their mean is close.
    #[default]
    MeanOfLastTwo,
}

/// Which sum to evaluate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Every emitter for every receiver, O(n²): the reference, for tests and
    /// small meshes.
    Exact,
    /// The [`Tree`]: a parent stands for its subtree unless the receiver is
    /// close, i.e. `d² · max(c, 0.3) < descend · max(A, R²)` with `d` the
    /// distance to the parent's centre, `A` its area, `R` its bounding radius
    /// and `c` its normal coherence ([`crate::Node::coherence`]: clusters whose
    /// normals disagree, e.g. both sides of a thin organ, are opened from
    /// further away). The paper descends when `d² < 4A`. `descend` must be
    /// finite and ≥ 1 (so a parent holding the receiver is always opened);
    /// larger is slower and closer to exact. Measured pass-1 error against the
    /// exact sum at `descend` 4 / 16 (tests/vertex_ao/hierarchy.rs): RMSE 0.033 / 0.011
    /// on the dragon (res4), 0.030 / 0.012 on the medical body, which costs
    /// about 2.7 times more node visits at 16; the hierarchy under-shadows (a
    /// large disk's solid angle saturates where the sum of its parts does not).
    Hierarchical {
        /// Descent factor; the default is 4 (the paper's).
        descend: f32,
    },
}

impl Default for Method {
    fn default() -> Self {
        Self::Hierarchical { descend: 4.0 }
    }
}

/// Everything that selects what is computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Shadow term; default [`ShadowForm::SolidAngle`] (see the crate docs).
    pub form: ShadowForm,
    /// Number of passes, 1 to [`Settings::MAX_PASSES`]; default 2.
    pub passes: u32,
    /// How the passes are combined; default [`Combine::MeanOfLastTwo`].
    pub combine: Combine,
    /// Exact or hierarchical sum; default hierarchical with `descend` 4.
    pub method: Method,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            form: ShadowForm::default(),
            passes: 2,
            combine: Combine::default(),
            method: Method::default(),
        }
    }
}

impl Settings {
    /// The largest accepted [`Settings::passes`].
    pub const MAX_PASSES: u32 = 16;

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), Error> {
        if !(1..=Self::MAX_PASSES).contains(&self.passes) {
            return Err(Error::InvalidSettings(format!(
                "passes = {} (valid 1..={})",
                self.passes,
                Self::MAX_PASSES
            )));
        }
        if let Method::Hierarchical { descend } = self.method
            && !(descend.is_finite() && descend >= 1.0)
        {
            return Err(Error::InvalidSettings(format!(
                "descend = {descend} (valid: finite, >= 1)"
            )));
        }
        Ok(())
    }

    /// The descent factor the traversal uses (0 for the exact sum's flat tree,
    /// which has no parents).
    pub(crate) fn descend(&self) -> f32 {
        match self.method {
            Method::Exact => 0.0,
            Method::Hierarchical { descend } => descend,
        }
    }

    /// The tree this method walks.
    pub(crate) fn tree(&self, elements: &crate::Elements) -> Tree {
        match self.method {
            Method::Exact => Tree::flat(elements),
            Method::Hierarchical { .. } => Tree::build(elements),
        }
    }
}

/// One pass's raw result per receiver: summed shadow and summed `shadow · v`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gathered {
    /// Σ weight · shadow (≥ 0; may exceed 1).
    pub shadow: f32,
    /// Σ weight · shadow · v, v the unit vector towards each emitter.
    pub towards: Vec3,
}

/// Runs `settings.passes` passes of `pass(weights)` (weights per tree node,
/// `None` in pass 1) and combines them. `normals` are the receivers'.
pub(crate) fn run<F>(
    tree: &Tree,
    normals: &[Vec3],
    settings: &Settings,
    mut pass: F,
) -> Result<VertexAo, Error>
where
    F: FnMut(Option<&[f32]>) -> Result<Vec<Gathered>, Error>,
{
    settings.validate()?;
    let finish = |g: &[Gathered]| -> (Vec<f32>, Vec<Vec3>) {
        let a = g.iter().map(|g| (1.0 - g.shadow).clamp(0.0, 1.0)).collect();
        let b = g.iter().zip(normals).map(|(g, &n)| n - g.towards).collect();
        (a, b)
    };
    let mut previous: Option<(Vec<f32>, Vec<Vec3>)> = None;
    let mut current = finish(&pass(None)?);
    for _ in 1..settings.passes {
        let weights = tree.weights(&current.0);
        let next = finish(&pass(Some(&weights))?);
        previous = Some(std::mem::replace(&mut current, next));
    }
    let (accessibility, bent) = match (settings.combine, previous) {
        (Combine::MeanOfLastTwo, Some((pa, pb))) => (
            current
                .0
                .iter()
                .zip(&pa)
                .map(|(a, b)| 0.5 * (a + b))
                .collect(),
            current.1.iter().zip(&pb).map(|(a, b)| *a + *b).collect(),
        ),
        _ => current,
    };
    let bent_normals = bent
        .iter()
        .zip(normals)
        .map(|(b, &n)| b.try_normalize().unwrap_or(n))
        .collect();
    Ok(VertexAo {
        accessibility,
        bent_normals,
    })
}
