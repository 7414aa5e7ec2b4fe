//! What a node declares: the named textures it reads and writes, and for
//! each texture it writes, who allocates it.

/// The names of the resources the built-in nodes exchange.
pub mod names {
    /// Hardware depth of the scene (Depth32Float, reversed-Z).
    pub const DEPTH: &str = "depth";
    /// View-space normals (Rgba16Float: xyz, w = 1 on geometry, 0 on sky).
    pub const NORMALS: &str = "normals";
    /// The second depth layer (Depth32Float, same convention as `depth`):
    /// per pixel the nearest surface at least the SAO settings' separation
    /// behind the first, the far value where there is none. Rendered by the
    /// prepass's depth peel only when a node that runs reads it.
    pub const SECOND_DEPTH: &str = "second_depth";
    /// SAO visibility (R32Float, `.r` = A), owned by the SAO node.
    pub const AO: &str = "ao";
    /// SAO bent normals (Rgba16Float, view space), owned by the SAO node.
    pub const BENT_NORMALS: &str = "bent_normals";
    /// Environment-lit colour (Rgba8Unorm, gamma-encoded).
    pub const LIT: &str = "lit";
    /// Plain-shaded colour (Rgba8Unorm, gamma-encoded).
    pub const SHADED: &str = "shaded";
    /// A debug view's colour (Rgba8Unorm, gamma-encoded).
    pub const DEBUG_VIEW: &str = "debug_view";
}

/// A texture the graph allocates (a transient): its size relative to the
/// frame, format and usages. Two transients with equal size and format may
/// share one texture when their lifetimes do not overlap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TextureDesc {
    /// Format.
    pub format: wgpu::TextureFormat,
    /// Size = frame size / `divisor` (rounded down, at least 1 texel); 1 = full size.
    pub divisor: u32,
    /// Usages the writer and its readers need.
    pub usage: wgpu::TextureUsages,
}

impl TextureDesc {
    /// A full-size texture.
    pub fn full(format: wgpu::TextureFormat, usage: wgpu::TextureUsages) -> Self {
        Self {
            format,
            divisor: 1,
            usage,
        }
    }

    /// Its size for a `width` x `height` frame.
    pub fn size(&self, width: u32, height: u32) -> (u32, u32) {
        let d = self.divisor.max(1);
        ((width / d).max(1), (height / d).max(1))
    }

    /// Whether `other` may live in the same texture (same format and size).
    pub fn compatible(&self, other: &Self) -> bool {
        self.format == other.format && self.divisor.max(1) == other.divisor.max(1)
    }
}

/// Who provides a resource a node writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Provider {
    /// The graph allocates it (a transient) and hands it to the writer.
    Graph(TextureDesc),
    /// The writing node owns it (e.g. [`sao::SaoNode::output`]) and hands it
    /// to the graph after its `prepare`.
    Node,
}

/// The resources one node reads and writes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NodeIo {
    /// Names it reads; each must be written by some node.
    pub reads: Vec<&'static str>,
    /// Names it writes and who provides each.
    pub writes: Vec<(&'static str, Provider)>,
    /// Written names the node needs even when nothing reads them (a render
    /// pass's depth attachment): allocated whenever the node runs.
    pub kept: Vec<&'static str>,
}

impl NodeIo {
    /// Adds a read.
    pub fn read(mut self, name: &'static str) -> Self {
        self.reads.push(name);
        self
    }

    /// Adds a read when `cond` holds.
    pub fn read_if(self, cond: bool, name: &'static str) -> Self {
        if cond { self.read(name) } else { self }
    }

    /// Adds a graph-allocated write.
    pub fn write(mut self, name: &'static str, desc: TextureDesc) -> Self {
        self.writes.push((name, Provider::Graph(desc)));
        self
    }

    /// Adds a graph-allocated write that is allocated whenever the node runs,
    /// read or not (e.g. the depth buffer a geometry pass tests against).
    pub fn write_kept(mut self, name: &'static str, desc: TextureDesc) -> Self {
        self.kept.push(name);
        self.write(name, desc)
    }

    /// Adds a write the node provides itself.
    pub fn write_owned(mut self, name: &'static str) -> Self {
        self.writes.push((name, Provider::Node));
        self
    }
}
