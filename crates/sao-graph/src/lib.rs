//! A small render graph of effect nodes around [`sao::SaoNode`]: a reference
//! integration showing how an engine schedules SAO so that a scene pays only
//! for the effects it uses. It is not a general engine.
//!
//! # The model
//!
//! - A [`Node`] declares, once, the named textures it reads and writes
//!   ([`NodeIo`]). A texture it writes is either a *transient* the graph
//!   allocates ([`Provider::Graph`] with a [`TextureDesc`]: format, size
//!   relative to the frame, usages) or one the node owns ([`Provider::Node`]:
//!   the SAO node's output and bent normals, handed over after its `prepare`).
//! - [`Graph::new`] compiles the declarations ([`plan::compile`], CPU only):
//!   a node reading what nobody writes, two writers of one name, or a cycle is
//!   a [`GraphError`] naming the node and the resource. From the requested
//!   output it walks the reads backwards: nodes it never reaches are
//!   *culled* (never prepared, never recorded), a written resource nothing
//!   that runs reads is *dead* (not allocated, and the writer is told, so the
//!   prepass skips normals and SAO skips bent normals nobody reads).
//! - Each live transient gets a *slot*; transients with the same format and
//!   size whose lifetimes (writer to last reader, in execution order) do not
//!   overlap share one texture.
//! - Per frame: [`Graph::prepare`] (re)allocates slots on resize and prepares
//!   the running nodes in order; [`Graph::encode`] records them;
//!   [`Graph::recorded`] lists the passes recorded, and
//!   [`Graph::read_timings`] gives per-pass GPU timestamps of the graph's own
//!   passes and of the SAO node's where the device has `TIMESTAMP_QUERY`.
//!
//! [`build()`] turns a scene's [`sao_scene::Effects`] into such a graph of the
//! built-in [`nodes`]: depth (+ normal) prepass, SAO, environment lighting,
//! plain shading and debug views.
//!
//! # Scheduling `SaoNode` in your own graph
//!
//! [`nodes::SaoEffect`] is the whole recipe, in four calls:
//!
//! 1. Declare it after the depth prepass: it reads your depth texture (and,
//!    optionally, a view-space normal texture) and writes only textures it
//!    owns: [`sao::SaoNode::output`] (R32Float, `.r` = visibility) and, with
//!    [`sao::SaoSettings::bent_normals`], [`sao::SaoNode::bent_normals`].
//!    Allocate nothing for it; never alias its outputs with your transients.
//! 2. `prepare(device, queue, inputs, camera, settings)` in your prepare phase,
//!    every frame: it validates, uploads, and reallocates its targets only
//!    when the size or the needed mips change. Turn `bent_normals` on only
//!    when a consumer that runs this frame reads them.
//! 3. `encode(&mut encoder)` in your record phase, anywhere after the depth
//!    prepass was recorded and before the first reader. It only records
//!    compute passes ([`sao::SaoNode::passes`] says which), never submits.
//! 4. After the submission, [`sao::SaoNode::read_timings`] if you built it
//!    with timestamps.
//!
//! Readers use `textureLoad` (the outputs are not filterable).
//!
//! ```no_run
//! # fn demo(device: &wgpu::Device, queue: &wgpu::Queue, scene: &sao_scene::Scene) -> Result<(), Box<dyn std::error::Error>> {
//! use sao_graph::{EffectsConfig, FrameInputs, build, sao_settings};
//! let effects = sao_scene::Effects::for_procedural("box_on_plane", scene);
//! let mut graph = build(device, queue, &EffectsConfig::new(effects))?; // once
//! let gpu_scene = sao_scene::gpu::GpuScene::new(device, scene)?;
//! let camera = sao::SaoCamera::perspective(scene.view.fov_y, scene.view.near,
//!     f64::INFINITY, sao::DepthConvention::ReversedZ);
//! let frame = FrameInputs { scene: &gpu_scene, view: scene.view, camera, width: 640,
//!     height: 360, visible: &[], sao: sao_settings(&effects, Default::default()) };
//! graph.prepare(device, queue, &frame)?; // every frame
//! let mut encoder = device.create_command_encoder(&Default::default());
//! graph.encode(device, queue, &mut encoder, &frame);
//! queue.submit([encoder.finish()]);
//! println!("ran {:?}, culled {:?}", graph.running(), graph.culled());
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

mod build;
pub mod environment;
mod error;
mod graph;
mod kernel;
mod node;
pub mod nodes;
pub mod plan;
mod resource;
pub mod sh;
mod timing;

pub use build::{EffectsConfig, FinalView, build, sao_settings};
pub use error::GraphError;
pub use graph::{Graph, GraphOptions};
pub use node::{
    EncodeContext, FrameInputs, Node, PrepareContext, RecordedPass, Resource, Resources,
};
pub use resource::{NodeIo, Provider, TextureDesc, names};
pub use timing::PassTiming;
