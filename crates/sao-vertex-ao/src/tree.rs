//! The emitter hierarchy: a binary tree of disks in depth-first order with skip
//! links (stackless traversal, the same on the CPU and in WGSL). Leaves are the
//! elements with non-zero area; a parent has the summed area and the
//! area-weighted position and normal of its children. [`Tree::flat`] is the
//! leaves alone, which makes the same walk the exact O(n²) sum.

use crate::Elements;
use glam::Vec3;

/// [`Node::element`] of a parent node.
pub const PARENT: u32 = u32::MAX;

/// One disk of the hierarchy, laid out as the WGSL `Node` struct (48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Node {
    /// Disk centre: the element's position, or the area-weighted mean of the
    /// children's centres.
    pub position: [f32; 3],
    /// Disk area (squared scene units): the element's, or the children's sum.
    pub area: f32,
    /// Unit disk normal (area-weighted mean of the children's, normalized; may
    /// be zero where they cancel, and then the parent casts no shadow).
    pub normal: [f32; 3],
    /// Radius of a sphere around `position` holding every descendant's centre
    /// (0 for a leaf).
    pub radius: f32,
    /// Index of the next node after this subtree (the node count at the end).
    pub skip: u32,
    /// The element index of a leaf, or [`PARENT`].
    pub element: u32,
    /// How much the descendants' normals agree: `|Σ a n| / Σ a` in `[0, 1]`
    /// (1 for a leaf or a flat cluster).
    pub coherence: f32,
    /// Padding to the WGSL struct's 16-byte alignment.
    pub _pad: u32,
}

/// Emitter disks in depth-first order.
#[derive(Clone, Debug, Default)]
pub struct Tree {
    nodes: Vec<Node>,
}

fn leaf(elements: &Elements, i: u32, skip: u32) -> Node {
    let k = i as usize;
    Node {
        position: elements.positions()[k].to_array(),
        area: elements.areas()[k],
        normal: elements.normals()[k].to_array(),
        radius: 0.0,
        skip,
        element: i,
        coherence: 1.0,
        _pad: 0,
    }
}

fn emitters(elements: &Elements) -> Vec<u32> {
    (0..elements.len() as u32)
        .filter(|&i| elements.areas()[i as usize] > 0.0)
        .collect()
}

impl Tree {
    /// Every element with non-zero area as a leaf, no parents: walking it is the
    /// exact sum.
    pub fn flat(elements: &Elements) -> Self {
        let nodes = emitters(elements)
            .into_iter()
            .enumerate()
            .map(|(k, i)| leaf(elements, i, k as u32 + 1))
            .collect();
        Self { nodes }
    }

    /// The hierarchy: elements with non-zero area split recursively at the
    /// median of their centres along the longest axis, O(n log n).
    pub fn build(elements: &Elements) -> Self {
        let mut ids = emitters(elements);
        let mut nodes = Vec::with_capacity(2 * ids.len());
        if !ids.is_empty() {
            split(elements, &mut ids, &mut nodes);
        }
        Self { nodes }
    }

    /// The nodes in depth-first order.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Bytes held by the nodes.
    pub fn bytes(&self) -> usize {
        self.nodes.len() * size_of::<Node>()
    }

    /// Per-node emitter weights from per-element accessibility: a leaf takes
    /// its element's, a parent the area-weighted mean of its children's.
    pub fn weights(&self, accessibility: &[f32]) -> Vec<f32> {
        let mut w = vec![0.0f32; self.nodes.len()];
        for i in (0..self.nodes.len()).rev() {
            let node = &self.nodes[i];
            w[i] = if node.element == PARENT {
                let (l, r) = (i + 1, self.nodes[i + 1].skip as usize);
                let (al, ar) = (self.nodes[l].area, self.nodes[r].area);
                (al * w[l] + ar * w[r]) / (al + ar)
            } else {
                accessibility[node.element as usize]
            };
        }
        w
    }
}

/// Builds the subtree of `ids` at the end of `nodes`; returns its root index.
fn split(elements: &Elements, ids: &mut [u32], nodes: &mut Vec<Node>) -> usize {
    let at = nodes.len();
    if ids.len() == 1 {
        nodes.push(leaf(elements, ids[0], at as u32 + 1));
        return at;
    }
    let pos = |i: u32| elements.positions()[i as usize];
    let (lo, hi) = ids
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &i| {
            (lo.min(pos(i)), hi.max(pos(i)))
        });
    let axis = (hi - lo).max_position();
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&a, &b| pos(a)[axis].total_cmp(&pos(b)[axis]));
    nodes.push(Node::default());
    let (left, right) = ids.split_at_mut(mid);
    let l = split(elements, left, nodes);
    let r = split(elements, right, nodes);
    let (a, b) = (nodes[l], nodes[r]);
    let area = a.area + b.area;
    let position = (Vec3::from(a.position) * a.area + Vec3::from(b.position) * b.area) / area;
    let sum = Vec3::from(a.normal) * (a.area * a.coherence)
        + Vec3::from(b.normal) * (b.area * b.coherence);
    let coherence = (sum.length() / area).clamp(0.0, 1.0);
    let normal = sum.normalize_or_zero();
    let radius = [a, b]
        .iter()
        .map(|c| Vec3::from(c.position).distance(position) + c.radius)
        .fold(0.0f32, f32::max);
    nodes[at] = Node {
        position: position.to_array(),
        area,
        normal: normal.to_array(),
        radius,
        skip: nodes.len() as u32,
        element: PARENT,
        coherence,
        _pad: 0,
    };
    at
}
