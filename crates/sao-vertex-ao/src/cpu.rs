//! The reference CPU sum on all cores (rayon): one stackless walk of the
//! [`Tree`] per receiver, accumulating shadow and the bent-normal offset in
//! the same loop.

use crate::passes::{self, Gathered};
use crate::tree::PARENT;
use crate::{Elements, Error, Settings, ShadowForm, Tree, VertexAo};
use glam::Vec3;
use rayon::prelude::*;

/// Floor of a parent's coherence in the descent test (a cluster whose normals
/// cancel is opened from 1/sqrt(MIN_COHERENCE) times further, not forever).
const MIN_COHERENCE: f32 = 0.3;

/// Accessibility and bent normals of every element, `settings.passes` passes.
pub fn compute(elements: &Elements, settings: &Settings) -> Result<VertexAo, Error> {
    settings.validate()?;
    let tree = settings.tree(elements);
    compute_with(elements, &tree, settings)
}

/// [`compute`] over a tree built beforehand (it must come from `elements`:
/// [`Tree::flat`] for the exact sum, [`Tree::build`] for the hierarchy; the
/// walk is the same, `settings.method` only gives the descent factor).
pub fn compute_with(
    elements: &Elements,
    tree: &Tree,
    settings: &Settings,
) -> Result<VertexAo, Error> {
    let receivers: Vec<u32> = (0..elements.len() as u32).collect();
    passes::run(tree, elements.normals(), settings, |weights| {
        Ok(gather(elements, tree, settings, weights, &receivers))
    })
}

/// One pass for the given receivers (element indices, each `< elements.len()`,
/// else this panics): the raw sums, no clamping. `weights` are per tree node
/// ([`Tree::weights`]) or `None` for pass 1. Use it to check a subset of
/// receivers against the exact sum on large meshes.
pub fn gather(
    elements: &Elements,
    tree: &Tree,
    settings: &Settings,
    weights: Option<&[f32]>,
    receivers: &[u32],
) -> Vec<Gathered> {
    let descend = settings.descend();
    receivers
        .par_iter()
        .map(|&i| {
            let k = i as usize;
            walk(
                tree,
                settings.form,
                descend,
                weights,
                elements.positions()[k],
                elements.normals()[k],
                i,
            )
            .0
        })
        .collect()
}

/// How many nodes the walk evaluates or opens for each receiver (the cost of
/// [`gather`]; `elements.len()` minus one for the exact sum).
pub fn visits(
    elements: &Elements,
    tree: &Tree,
    settings: &Settings,
    receivers: &[u32],
) -> Vec<u32> {
    let descend = settings.descend();
    receivers
        .par_iter()
        .map(|&i| {
            let k = i as usize;
            let (p, n) = (elements.positions()[k], elements.normals()[k]);
            walk(tree, settings.form, descend, None, p, n, i).1
        })
        .collect()
}

fn walk(
    tree: &Tree,
    form: ShadowForm,
    descend: f32,
    weights: Option<&[f32]>,
    p: Vec3,
    n: Vec3,
    me: u32,
) -> (Gathered, u32) {
    let nodes = tree.nodes();
    let mut g = Gathered::default();
    let mut i = 0;
    let mut visited = 0;
    while i < nodes.len() {
        let node = &nodes[i];
        visited += 1;
        let e = Vec3::from(node.position);
        if node.element == PARENT {
            let d2 = e.distance_squared(p);
            if d2 * node.coherence.max(MIN_COHERENCE)
                < descend * node.area.max(node.radius * node.radius)
            {
                i += 1;
                continue;
            }
        } else if node.element == me {
            i = node.skip as usize;
            continue;
        }
        let (s, v) = form.term(p, n, e, Vec3::from(node.normal), node.area);
        let s = s * weights.map_or(1.0, |w| w[i]);
        g.shadow += s;
        g.towards += s * v;
        i = node.skip as usize;
    }
    (g, visited)
}
