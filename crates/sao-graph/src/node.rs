//! The [`Node`] trait every effect implements, and what the graph hands a
//! node when it prepares ([`PrepareContext`]) and records ([`EncodeContext`]).

use crate::plan::Plan;
use crate::timing::GpuTimer;
use crate::{GraphError, NodeIo};
use sao::{SaoCamera, SaoSettings};
use sao_scene::View;
use sao_scene::gpu::GpuScene;
use std::collections::HashMap;

/// Everything one frame depends on besides the nodes' own configuration.
#[derive(Clone, Copy)]
pub struct FrameInputs<'a> {
    /// The geometry the prepass draws.
    pub scene: &'a GpuScene,
    /// Camera placement (world space).
    pub view: View,
    /// The projection the prepass renders with and the SAO node is told about.
    pub camera: SaoCamera,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Per object of the scene: drawn at all (empty: all drawn).
    pub visible: &'a [bool],
    /// SAO tuning. The SAO node uses it as is except `bent_normals`, which
    /// the graph turns on only when a node that runs reads the bent normals.
    pub sao: SaoSettings,
}

/// A texture the graph can hand to a node: allocated by the graph, or owned
/// by the node that wrote it (then `texture` may be `None` when only a view
/// is exposed, as for [`sao::SaoNode::bent_normals`]).
#[derive(Clone, Debug)]
pub struct Resource {
    /// The texture, when known.
    pub texture: Option<wgpu::Texture>,
    /// A view of all of it.
    pub view: wgpu::TextureView,
}

/// The resources available so far this frame, by name.
#[derive(Default)]
pub struct Resources {
    map: HashMap<&'static str, Resource>,
}

impl Resources {
    /// The resource called `name`, if it exists this frame. A node-owned
    /// output can be absent even when declared (the node may not produce it
    /// on this adapter or in this version); readers fall back where they can.
    pub fn get(&self, name: &str) -> Option<&Resource> {
        self.map.get(name)
    }

    /// Its view.
    pub fn view(&self, name: &str) -> Option<&wgpu::TextureView> {
        self.get(name).map(|r| &r.view)
    }

    /// Its texture, when known.
    pub fn texture(&self, name: &str) -> Option<&wgpu::Texture> {
        self.get(name).and_then(|r| r.texture.as_ref())
    }

    pub(crate) fn insert(&mut self, name: &'static str, r: Resource) {
        self.map.insert(name, r);
    }

    pub(crate) fn clear(&mut self) {
        self.map.clear();
    }
}

/// What a node sees in [`Node::prepare`].
pub struct PrepareContext<'a> {
    /// The device.
    pub device: &'a wgpu::Device,
    /// Its queue (uniform uploads).
    pub queue: &'a wgpu::Queue,
    /// This frame's inputs.
    pub frame: &'a FrameInputs<'a>,
    /// Graph-allocated textures, and outputs of nodes prepared before this one.
    pub resources: &'a Resources,
    pub(crate) plan: &'a Plan,
}

impl PrepareContext<'_> {
    /// Whether a node that runs reads `name` (or it is the output). A node
    /// should skip writing an output that is not live: it is not allocated.
    pub fn is_live(&self, name: &str) -> bool {
        self.plan.is_live(name)
    }
}

/// One pass a node recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedPass {
    /// The node.
    pub node: &'static str,
    /// The pass label.
    pub pass: String,
    pub(crate) query: Option<u32>,
}

/// What a node sees in [`Node::encode`]: the frame, the resources, and the
/// calls that record (and time) its passes.
pub struct EncodeContext<'a> {
    /// The device.
    pub device: &'a wgpu::Device,
    /// Its queue.
    pub queue: &'a wgpu::Queue,
    /// This frame's inputs.
    pub frame: &'a FrameInputs<'a>,
    /// Every resource of this frame.
    pub resources: &'a Resources,
    pub(crate) node: &'static str,
    pub(crate) timer: Option<&'a mut GpuTimer>,
    pub(crate) recorded: &'a mut Vec<RecordedPass>,
}

impl EncodeContext<'_> {
    /// Records one compute pass: `record` gets the timestamp writes to put
    /// in its `ComputePassDescriptor` (None when timing is off).
    pub fn compute_pass(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        label: &str,
        record: impl FnOnce(&mut wgpu::CommandEncoder, Option<wgpu::ComputePassTimestampWrites<'_>>),
    ) {
        let query = self.timer.as_mut().and_then(|t| t.next());
        self.log(label, query);
        let writes = self
            .timer
            .as_ref()
            .zip(query)
            .map(|(t, q)| t.compute_writes(q));
        record(encoder, writes);
    }

    /// Records work by code that takes no timestamp writes (a foreign
    /// pass), bracketed by two empty timestamp-only compute passes.
    pub fn bracketed(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        label: &str,
        record: impl FnOnce(&mut wgpu::CommandEncoder),
    ) {
        let query = self.timer.as_mut().and_then(|t| t.next());
        self.log(label, query);
        if let (Some(t), Some(q)) = (self.timer.as_ref(), query) {
            t.mark(encoder, q, false);
        }
        record(encoder);
        if let (Some(t), Some(q)) = (self.timer.as_ref(), query) {
            t.mark(encoder, q, true);
        }
    }

    /// Notes a pass the node times itself (see [`Node::own_timings`]).
    pub fn note(&mut self, label: &str) {
        self.log(label, None);
    }

    fn log(&mut self, label: &str, query: Option<u32>) {
        self.recorded.push(RecordedPass {
            node: self.node,
            pass: label.to_string(),
            query,
        });
    }
}

/// An effect: declares what it reads and writes; prepares (uploads,
/// allocates what it owns, builds bind groups); records passes.
pub trait Node: std::any::Any {
    /// A unique name (errors and timings use it).
    fn name(&self) -> &'static str;

    /// What it reads and writes. Asked once, when the graph is built.
    fn io(&self) -> NodeIo;

    /// Called every frame before any node records, in execution order;
    /// may allocate what the node owns. Default: nothing to do.
    fn prepare(&mut self, cx: &PrepareContext<'_>) -> Result<(), GraphError> {
        let _ = cx;
        Ok(())
    }

    /// A resource the node owns and declared with
    /// [`crate::NodeIo::write_owned`], after `prepare`. Default: none.
    fn provide(&self, resource: &str) -> Option<Resource> {
        let _ = resource;
        None
    }

    /// Records the node's passes.
    fn encode(&self, encoder: &mut wgpu::CommandEncoder, cx: &mut EncodeContext<'_>);

    /// GPU times of passes the node times itself, (label, ms), after the
    /// frame was submitted. Default: none.
    fn own_timings(&self, device: &wgpu::Device) -> Result<Vec<(String, f64)>, GraphError> {
        let _ = device;
        Ok(Vec::new())
    }
}
