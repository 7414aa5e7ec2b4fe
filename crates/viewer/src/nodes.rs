//! The scene's node tree (one node per glTF node, e.g. per organ) with a
//! visibility flag and a display mode per node. A node is drawn when it and
//! all its ancestors are visible and none of them is hidden by mode.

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
        }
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

    /// Per node: (drawn, drawn as AO only). Parents come before children in
    /// a loaded scene, but this does not rely on it.
    pub fn effective(&self) -> (Vec<bool>, Vec<bool>) {
        let n = self.len();
        let mut drawn = vec![true; n];
        let mut ao_only = vec![false; n];
        for i in 0..n {
            let mut node = Some(i);
            let mut steps = 0;
            while let Some(j) = node {
                if !self.visible[j] || self.mode[j] == NodeMode::Hidden {
                    drawn[i] = false;
                }
                steps += 1;
                node = self.parents[j].filter(|_| steps <= n);
            }
            ao_only[i] = self.mode[i] == NodeMode::AoOnly;
        }
        (drawn, ao_only)
    }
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
    fn mode_applies_to_descendants() {
        let mut t = tree();
        t.set_mode_recursive(1, NodeMode::AoOnly);
        assert_eq!(t.effective().1, vec![false, true, true, false]);
        t.set_all_visible(false);
        assert!(t.effective().0.iter().all(|&d| !d));
    }
}
