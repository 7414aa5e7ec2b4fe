//! The scene's node tree (one node per glTF node, e.g. per organ) with a
//! visibility flag and a display mode per node. A node is drawn when it and
//! all its ancestors are visible and none of them is hidden by mode; that
//! is propagated top-down once per change ([`NodeTree::effective_cached`]),
//! never by walking each node's ancestors. Also the selection, the expanded
//! rows and the name search of the scene panel, whose list of rows is
//! rebuilt only when those change ([`NodeTree::rows`]).

use sao_scene::Scene;

/// How one node is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NodeMode {
    /// Shaded like the view's mode says.
    #[default]
    Shaded,
    /// Its ambient visibility alone, grey (in the shaded views too).
    AoOnly,
    /// Not drawn (and casts no occlusion).
    Hidden,
}

impl NodeMode {
    /// Every mode, in menu order.
    pub const ALL: [NodeMode; 3] = [Self::Shaded, Self::AoOnly, Self::Hidden];

    /// Menu label.
    pub fn label(self) -> &'static str {
        match self {
            Self::Shaded => "shaded",
            Self::AoOnly => "AO",
            Self::Hidden => "hidden",
        }
    }
}

/// Per-node state, indexed like [`Scene::objects`].
#[derive(Clone, Debug, Default)]
pub struct NodeTree {
    /// Node names.
    pub names: Vec<String>,
    /// Parent of each node.
    pub parents: Vec<Option<usize>>,
    /// Children of each node, in file order.
    pub children: Vec<Vec<usize>>,
    /// Nodes without a parent, in file order.
    pub roots: Vec<usize>,
    /// Triangles of each node's own mesh.
    pub triangles: Vec<usize>,
    /// The visibility checkbox of each node.
    pub visible: Vec<bool>,
    /// The display mode of each node.
    pub mode: Vec<NodeMode>,
    /// The colour each node's swatch shows, linear RGB: its own
    /// (`Object::color`, the default grey without one) until edited.
    pub colors: Vec<[f32; 3]>,
    /// Whether the node's colour was edited: it is then drawn in
    /// [`NodeTree::colors`] instead of its vertex colours.
    pub color_edited: Vec<bool>,
    /// Each node's own colour (what [`NodeTree::reset_colors`] restores).
    own_colors: Vec<[f32; 3]>,
    /// Each node's opacity in `[0, 1]` (1: opaque, the default; below 1 it is
    /// drawn see-through and left out of SAO's depth; 0: not drawn).
    pub opacity: Vec<f32>,
    /// Whether each node is selected (picked in the view or clicked in the list).
    pub selected: Vec<bool>,
    /// Whether each node's children are listed below it.
    expanded: Vec<bool>,
    /// The name search: rows list the nodes whose name contains it
    /// (ASCII case-insensitive), flat; empty: the tree.
    search: String,
    /// The panel's rows (node, depth) and whether they need rebuilding.
    rows: Vec<(usize, u32)>,
    rows_stale: bool,
    /// The visibility and modes `effective` was last computed for, and its result.
    effective: Option<EffectiveCache>,
    /// Nodes visited by the last propagation, and propagations so far
    /// (work counters for the tests).
    visits: u64,
    propagations: u64,
}

/// The inputs and result of one top-down propagation.
#[derive(Clone, Debug)]
struct EffectiveCache {
    visible: Vec<bool>,
    mode: Vec<NodeMode>,
    drawn: Vec<bool>,
    ao_only: Vec<bool>,
}

impl NodeTree {
    /// Every node visible and shaded.
    pub fn new(scene: &Scene) -> Self {
        let n = scene.objects.len();
        let mut children = vec![Vec::new(); n];
        let mut roots = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            match o.parent.filter(|&p| p < n) {
                Some(p) => children[p].push(i),
                None => roots.push(i),
            }
        }
        let own_colors = own_colors(scene, &children, &roots);
        Self {
            names: scene.objects.iter().map(|o| o.name.clone()).collect(),
            parents: scene
                .objects
                .iter()
                .map(|o| o.parent.filter(|&p| p < n))
                .collect(),
            children,
            roots,
            triangles: scene.objects.iter().map(|o| o.indices.len() / 3).collect(),
            visible: vec![true; n],
            mode: vec![NodeMode::Shaded; n],
            colors: own_colors.clone(),
            color_edited: vec![false; n],
            own_colors,
            opacity: vec![1.0; n],
            selected: vec![false; n],
            expanded: vec![false; n],
            search: String::new(),
            rows: Vec::new(),
            rows_stale: true,
            effective: None,
            visits: 0,
            propagations: 0,
        }
    }

    /// The name search (see [`NodeTree::set_search`]).
    pub fn search(&self) -> &str {
        &self.search
    }

    /// Lists the nodes whose name contains `query` (ASCII case-insensitive)
    /// instead of the tree; an empty query lists the tree again.
    pub fn set_search(&mut self, query: &str) {
        if self.search != query {
            self.search = query.to_string();
            self.rows_stale = true;
        }
    }

    /// Whether `node`'s children are listed.
    pub fn is_expanded(&self, node: usize) -> bool {
        self.expanded.get(node).copied().unwrap_or(false)
    }

    /// Lists (or stops listing) `node`'s children.
    pub fn set_expanded(&mut self, node: usize, open: bool) {
        if let Some(e) = self.expanded.get_mut(node)
            && *e != open
        {
            *e = open;
            self.rows_stale = true;
        }
    }

    /// Expands every ancestor of `node`, so that its row is listed.
    pub fn reveal(&mut self, node: usize) {
        let mut at = self.parents.get(node).copied().flatten();
        let mut steps = 0;
        while let Some(p) = at.filter(|_| steps < self.len()) {
            self.set_expanded(p, true);
            at = self.parents[p];
            steps += 1;
        }
    }

    /// The scene panel's rows, (node, depth) in order: the tree's expanded
    /// part, or the search's matches (depth 0). Rebuilt only after the
    /// expansion or the search changed.
    pub fn rows(&mut self) -> &[(usize, u32)] {
        if self.rows_stale {
            self.rows = self.build_rows();
            self.rows_stale = false;
        }
        &self.rows
    }

    fn build_rows(&self) -> Vec<(usize, u32)> {
        if !self.search.is_empty() {
            let q = self.search.to_ascii_lowercase();
            return (0..self.len())
                .filter(|&i| self.names[i].to_ascii_lowercase().contains(&q))
                .map(|i| (i, 0))
                .collect();
        }
        let mut rows = Vec::new();
        let mut stack: Vec<(usize, u32)> = self.roots.iter().rev().map(|&r| (r, 0)).collect();
        while let Some((i, depth)) = stack.pop() {
            rows.push((i, depth));
            if self.expanded[i] {
                stack.extend(self.children[i].iter().rev().map(|&c| (c, depth + 1)));
            }
        }
        rows
    }

    /// Selects `node` alone (`None`: clears the selection).
    pub fn select_only(&mut self, node: Option<usize>) {
        self.selected.fill(false);
        if let Some(s) = node.and_then(|i| self.selected.get_mut(i)) {
            *s = true;
        }
    }

    /// The selected nodes, in index order.
    pub fn selection(&self) -> Vec<usize> {
        (0..self.len()).filter(|&i| self.selected[i]).collect()
    }

    /// The selected nodes and all their descendants, in index order.
    pub fn selection_subtrees(&self) -> Vec<usize> {
        let mut inside = vec![false; self.len()];
        let mut stack = self.selection();
        while let Some(i) = stack.pop() {
            if !inside[i] {
                inside[i] = true;
                stack.extend(self.children[i].iter().copied());
            }
        }
        (0..self.len()).filter(|&i| inside[i]).collect()
    }

    /// Shows only the selection: its nodes, their descendants and their
    /// ancestors become visible and shaded where they were hidden; every
    /// other node's checkbox is cleared. Nothing happens with nothing selected.
    pub fn isolate_selection(&mut self) {
        let keep = self.selection_subtrees();
        if keep.is_empty() {
            return;
        }
        self.visible.fill(false);
        for &i in &keep {
            let mut at = Some(i);
            let mut steps = 0;
            while let Some(j) = at.filter(|_| steps <= self.len()) {
                if self.visible[j] && j != i {
                    break; // the rest of the path is done
                }
                self.visible[j] = true;
                if self.mode[j] == NodeMode::Hidden {
                    self.mode[j] = NodeMode::Shaded;
                }
                at = self.parents[j];
                steps += 1;
            }
        }
    }

    /// Clears the selected nodes' checkboxes.
    pub fn hide_selection(&mut self) {
        for i in self.selection() {
            self.visible[i] = false;
        }
    }

    /// Every checkbox set and every hidden mode back to shaded.
    pub fn show_all(&mut self) {
        self.visible.fill(true);
        for m in &mut self.mode {
            if *m == NodeMode::Hidden {
                *m = NodeMode::Shaded;
            }
        }
    }

    /// Draws `node` and its descendants in the linear RGB colour `rgb`
    /// (each channel clamped to 0..=1).
    pub fn set_color(&mut self, node: usize, rgb: [f32; 3]) {
        if node >= self.len() {
            return;
        }
        let rgb = rgb.map(|v| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) });
        let mut stack = vec![node];
        while let Some(i) = stack.pop() {
            self.colors[i] = rgb;
            self.color_edited[i] = true;
            stack.extend(self.children[i].iter().copied());
        }
    }

    /// Sets the opacity of `node` and its descendants (clamped to 0..=1; NaN is 1).
    pub fn set_opacity(&mut self, node: usize, opacity: f32) {
        if node >= self.len() {
            return;
        }
        let a = if opacity.is_nan() {
            1.0
        } else {
            opacity.clamp(0.0, 1.0)
        };
        let mut stack = vec![node];
        while let Some(i) = stack.pop() {
            self.opacity[i] = a;
            stack.extend(self.children[i].iter().copied());
        }
    }

    /// Sets the opacity of every selected node and its descendants.
    pub fn set_selection_opacity(&mut self, opacity: f32) {
        for i in self.selection() {
            self.set_opacity(i, opacity);
        }
    }

    /// Every node back to its own colours.
    pub fn reset_colors(&mut self) {
        self.colors.clone_from(&self.own_colors);
        self.color_edited.fill(false);
    }

    /// Per node: the override colour the renderer draws (linear rgb, w 1)
    /// for an edited node, zeros (its own vertex colours) otherwise.
    pub fn tints(&self) -> Vec<[f32; 4]> {
        self.colors
            .iter()
            .zip(&self.color_edited)
            .map(|(c, &e)| if e { [c[0], c[1], c[2], 1.0] } else { [0.0; 4] })
            .collect()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the tree has no nodes.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The first node called `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Sets every visibility checkbox.
    pub fn set_all_visible(&mut self, visible: bool) {
        self.visible.fill(visible);
    }

    /// Sets the mode of `node` and of all its descendants.
    pub fn set_mode_recursive(&mut self, node: usize, mode: NodeMode) {
        let mut stack = vec![node];
        while let Some(i) = stack.pop() {
            self.mode[i] = mode;
            stack.extend(self.children[i].iter().copied());
        }
    }

    /// Per node: (drawn, drawn as AO only), propagated top-down from the
    /// roots: each node is visited once (O(nodes), whatever the depth). A
    /// node no root reaches (only possible in a hand-made scene whose
    /// parents form a cycle) is drawn by its own flags.
    pub fn effective(&self) -> (Vec<bool>, Vec<bool>) {
        self.propagate().0
    }

    fn propagate(&self) -> ((Vec<bool>, Vec<bool>), u64) {
        let n = self.len();
        let own = |i: usize| self.visible[i] && self.mode[i] != NodeMode::Hidden;
        let mut drawn: Vec<bool> = (0..n).map(own).collect();
        let ao_only = self.mode.iter().map(|&m| m == NodeMode::AoOnly).collect();
        let mut visits = 0u64;
        let mut stack: Vec<usize> = self.roots.clone();
        while let Some(i) = stack.pop() {
            visits += 1;
            for &c in &self.children[i] {
                drawn[c] = drawn[i] && own(c);
                stack.push(c);
            }
        }
        ((drawn, ao_only), visits)
    }

    /// [`NodeTree::effective`], recomputed only when a checkbox or mode
    /// changed since the last call (the check compares the flags, O(nodes)
    /// without walking the tree).
    pub fn effective_cached(&mut self) -> (&[bool], &[bool]) {
        let fresh = self
            .effective
            .as_ref()
            .is_some_and(|c| c.visible == self.visible && c.mode == self.mode);
        if !fresh {
            let ((drawn, ao_only), visits) = self.propagate();
            self.visits = visits;
            self.propagations += 1;
            self.effective = Some(EffectiveCache {
                visible: self.visible.clone(),
                mode: self.mode.clone(),
                drawn,
                ao_only,
            });
        }
        let c = self.effective.as_ref().expect("computed above");
        (&c.drawn, &c.ao_only)
    }

    /// Nodes the last recomputation of [`NodeTree::effective_cached`]
    /// visited: one visit per node reached from a root (it never walks
    /// ancestors). A work counter for tests.
    pub fn last_propagation_visits(&self) -> u64 {
        self.visits
    }

    /// How many times [`NodeTree::effective_cached`] recomputed.
    pub fn propagations(&self) -> u64 {
        self.propagations
    }
}

/// Each node's own colour (linear RGB): its object's colour; for a node
/// without one (a grouping node), its first descendant's that has one; else
/// the default grey. Computed children first, without recursion.
fn own_colors(scene: &Scene, children: &[Vec<usize>], roots: &[usize]) -> Vec<[f32; 3]> {
    let n = scene.objects.len();
    let mut resolved: Vec<Option<[f32; 3]>> = scene
        .objects
        .iter()
        .map(|o| o.color.map(|c| [c[0], c[1], c[2]]))
        .collect();
    // Post-order: (node, children done).
    let mut stack: Vec<(usize, bool)> = roots.iter().rev().map(|&r| (r, false)).collect();
    while let Some((i, done)) = stack.pop() {
        if done {
            if resolved[i].is_none() {
                resolved[i] = children[i].iter().find_map(|&c| resolved[c]);
            }
        } else {
            stack.push((i, true));
            stack.extend(children[i].iter().rev().map(|&c| (c, false)));
        }
    }
    (0..n)
        .map(|i| resolved[i].unwrap_or([sao_scene::DEFAULT_ALBEDO; 3]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sao_scene::Object;

    fn tree() -> NodeTree {
        let obj = |name: &str, parent| Object {
            name: name.into(),
            parent,
            ..Default::default()
        };
        NodeTree::new(&Scene {
            objects: vec![
                obj("body", None),
                obj("heart", Some(0)),
                obj("valve", Some(1)),
                obj("other", None),
            ],
            ..Default::default()
        })
    }

    #[test]
    fn hiding_a_parent_hides_its_subtree() {
        let mut t = tree();
        assert_eq!(t.roots, vec![0, 3]);
        t.visible[1] = false;
        assert_eq!(t.effective().0, vec![true, false, false, true]);
        t.visible[1] = true;
        t.mode[0] = NodeMode::Hidden;
        assert_eq!(t.effective().0, vec![false, false, false, true]);
    }

    #[test]
    fn colours_apply_to_descendants_and_groups_show_a_child_colour() {
        let mut t = tree();
        assert_eq!(t.tints(), vec![[0.0; 4]; 4], "no edit: own colours");
        t.set_color(1, [1.0, 0.0, 0.0]);
        let tints = t.tints();
        assert_eq!(tints[1], [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(tints[2], [1.0, 0.0, 0.0, 1.0], "the child follows");
        assert_eq!(tints[0], [0.0; 4]);
        t.reset_colors();
        assert_eq!(t.tints(), vec![[0.0; 4]; 4]);
        // A group's swatch is its first coloured descendant's colour.
        let obj = |parent, color| Object {
            parent,
            color,
            ..Default::default()
        };
        let t = NodeTree::new(&Scene {
            objects: vec![obj(None, None), obj(Some(0), Some([0.5, 0.25, 0.0, 1.0]))],
            ..Default::default()
        });
        assert_eq!(t.colors, vec![[0.5, 0.25, 0.0], [0.5, 0.25, 0.0]]);
    }

    #[test]
    fn a_deep_chain_is_propagated_once_per_change_in_one_visit_per_node() {
        const N: usize = 100_000;
        let objects = (0..N)
            .map(|i| Object {
                parent: i.checked_sub(1),
                ..Default::default()
            })
            .collect();
        let mut t = NodeTree::new(&Scene {
            objects,
            ..Default::default()
        });
        assert!(t.effective_cached().0.iter().all(|&d| d));
        // One visit per node: walking ancestors would take N(N+1)/2 = 5e9 steps.
        assert_eq!(t.last_propagation_visits(), N as u64);
        assert_eq!(t.propagations(), 1);
        // Unchanged: not recomputed.
        let _ = t.effective_cached();
        assert_eq!(t.propagations(), 1);
        // Hiding the node at depth N/2 hides everything below it.
        t.visible[N / 2] = false;
        let drawn = t.effective_cached().0.to_vec();
        assert_eq!(t.propagations(), 2);
        assert_eq!(t.last_propagation_visits(), N as u64);
        assert!(drawn[..N / 2].iter().all(|&d| d));
        assert!(drawn[N / 2..].iter().all(|&d| !d));
        assert_eq!(drawn, t.effective().0);
        // The panel lists one row (the root) until expanded.
        assert_eq!(t.rows().len(), 1);
        t.reveal(N - 1);
        assert_eq!(t.rows().len(), N);
    }

    #[test]
    fn search_isolate_and_show_all() {
        let mut t = tree();
        t.set_search("ALV");
        assert_eq!(t.rows(), &[(2, 0)], "valve, case-insensitive");
        t.set_search("");
        assert_eq!(t.rows(), &[(0, 0), (3, 0)]);
        t.select_only(Some(1));
        assert_eq!(t.selection_subtrees(), vec![1, 2]);
        t.isolate_selection();
        assert_eq!(t.effective().0, vec![true, true, true, false]);
        t.select_only(Some(2));
        t.hide_selection();
        assert_eq!(t.effective().0, vec![true, true, false, false]);
        t.mode[3] = NodeMode::Hidden;
        t.show_all();
        assert_eq!(t.effective().0, vec![true; 4]);
    }

    #[test]
    fn mode_applies_to_descendants() {
        let mut t = tree();
        t.set_mode_recursive(1, NodeMode::AoOnly);
        assert_eq!(t.effective().1, vec![false, true, true, false]);
        t.set_all_visible(false);
        assert!(t.effective().0.iter().all(|&d| !d));
    }
}
