//! [`Graph`]: the nodes, the compiled [`Plan`], the transient textures of
//! its slots, and the per-frame protocol (`prepare`, then `encode`, then
//! read the output and, after submitting, the timings).

use crate::node::{EncodeContext, FrameInputs, PrepareContext, RecordedPass, Resource, Resources};
use crate::plan::{Plan, compile};
use crate::resource::Provider;
use crate::timing::{GpuTimer, PassTiming};
use crate::{GraphError, Node};

/// Options fixed when the graph is built.
#[derive(Clone, Copy, Debug, Default)]
pub struct GraphOptions {
    /// Time the graph's own passes with GPU timestamps (needs
    /// `Features::TIMESTAMP_QUERY`). Nodes that time themselves (SAO) are
    /// configured separately.
    pub timestamps: bool,
}

/// A compiled graph of effect nodes for one final output.
pub struct Graph {
    nodes: Vec<Box<dyn Node>>,
    plan: Plan,
    /// One texture per plan slot, for the current size.
    slots: Vec<Resource>,
    size: Option<(u32, u32)>,
    allocations: u32,
    resources: Resources,
    prepared: bool,
    timer: Option<GpuTimer>,
    recorded: Vec<RecordedPass>,
    /// The passes of the frames whose timestamps may still be read
    /// (graph timer's frame number, passes), newest last.
    timed_frames: Vec<(u64, Vec<RecordedPass>)>,
}

impl Graph {
    /// Validates the nodes' declarations and schedules what `output` needs
    /// (see [`crate::plan::compile`]). Allocates nothing yet.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        nodes: Vec<Box<dyn Node>>,
        output: &'static str,
        options: GraphOptions,
    ) -> Result<Self, GraphError> {
        if options.timestamps && !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return Err(GraphError::NoTimestamps);
        }
        let decls: Vec<_> = nodes.iter().map(|n| (n.name(), n.io())).collect();
        let plan = compile(&decls, output)?;
        Ok(Self {
            nodes,
            plan,
            slots: Vec::new(),
            size: None,
            allocations: 0,
            resources: Resources::default(),
            prepared: false,
            timer: options.timestamps.then(|| GpuTimer::new(device, queue)),
            recorded: Vec::new(),
            timed_frames: Vec::new(),
        })
    }

    /// The schedule.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The first registered node of type `T` (e.g. [`crate::nodes::SaoEffect`]).
    pub fn node<T: Node>(&self) -> Option<&T> {
        self.nodes
            .iter()
            .find_map(|n| (&**n as &dyn std::any::Any).downcast_ref::<T>())
    }

    /// Names of the nodes that run, in execution order.
    pub fn running(&self) -> Vec<&'static str> {
        self.plan
            .order
            .iter()
            .map(|&i| self.nodes[i].name())
            .collect()
    }

    /// Names of the nodes that are culled (never prepared nor recorded).
    pub fn culled(&self) -> Vec<&'static str> {
        self.plan
            .culled
            .iter()
            .map(|&i| self.nodes[i].name())
            .collect()
    }

    /// Textures the graph has allocated for the current size (one per slot).
    pub fn allocated_textures(&self) -> usize {
        self.slots.len()
    }

    /// How many times the slots were (re)allocated (once per size change).
    pub fn allocations(&self) -> u32 {
        self.allocations
    }

    /// Allocates the slots for the frame's size (when it changed), then
    /// prepares every node that runs, in order. On error nothing is recorded
    /// by the next `encode`.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &FrameInputs<'_>,
    ) -> Result<(), GraphError> {
        self.prepared = false;
        let (width, height) = (frame.width, frame.height);
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(GraphError::InvalidSize { width, height, max });
        }
        if self.size != Some((width, height)) {
            self.allocate(device, width, height);
        }
        self.resources.clear();
        for r in &self.plan.resources {
            if let Some(slot) = r.slot {
                self.resources.insert(r.name, self.slots[slot].clone());
            }
        }
        for &i in &self.plan.order {
            let cx = PrepareContext {
                device,
                queue,
                frame,
                resources: &self.resources,
                plan: &self.plan,
            };
            self.nodes[i].prepare(&cx)?;
            for r in self
                .plan
                .resources
                .iter()
                .filter(|r| r.writer == i && r.live)
            {
                if r.provider == Provider::Node
                    && let Some(res) = self.nodes[i].provide(r.name)
                {
                    self.resources.insert(r.name, res);
                }
            }
        }
        if self.resources.get(self.plan.output).is_none() {
            return Err(GraphError::NotProvided {
                node: self.nodes[self
                    .plan
                    .resource(self.plan.output)
                    .expect("planned")
                    .writer]
                    .name(),
                resource: self.plan.output,
            });
        }
        self.prepared = true;
        Ok(())
    }

    fn allocate(&mut self, device: &wgpu::Device, width: u32, height: u32) {
        self.slots = self
            .plan
            .slots
            .iter()
            .enumerate()
            .map(|(i, desc)| {
                let (w, h) = desc.size(width, height);
                let texture = device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(&format!("graph slot {i}")),
                    size: wgpu::Extent3d {
                        width: w,
                        height: h,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: desc.format,
                    usage: desc.usage,
                    view_formats: &[],
                });
                Resource {
                    view: texture.create_view(&Default::default()),
                    texture: Some(texture),
                }
            })
            .collect();
        self.size = Some((width, height));
        self.allocations += 1;
    }

    /// Records every node that runs, in order, and resolves the graph's
    /// timestamps. Records nothing unless the last `prepare` succeeded.
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &FrameInputs<'_>,
    ) {
        self.recorded.clear();
        if !self.prepared {
            return;
        }
        if let Some(t) = &mut self.timer {
            t.reset();
        }
        for &i in &self.plan.order {
            let node = &self.nodes[i];
            let mut cx = EncodeContext {
                device,
                queue,
                frame,
                resources: &self.resources,
                node: node.name(),
                timer: self.timer.as_mut(),
                recorded: &mut self.recorded,
            };
            node.encode(encoder, &mut cx);
        }
        if let Some(timer) = &self.timer
            && let Some(frame) = timer.resolve(encoder)
        {
            self.timed_frames.retain(|(f, _)| timer.holds(*f));
            self.timed_frames.push((frame, self.recorded.clone()));
        }
    }

    /// The passes the last `encode` recorded, in order (each with its node).
    pub fn recorded(&self) -> &[RecordedPass] {
        &self.recorded
    }

    /// The final output of the last prepared frame.
    pub fn output(&self) -> Option<&Resource> {
        self.resources.get(self.plan.output)
    }

    /// Any resource of the last prepared frame (None when dead, culled or not provided).
    pub fn resource(&self, name: &str) -> Option<&Resource> {
        self.resources.get(name)
    }

    /// Never waits: the GPU time of every timed pass of the latest frame the
    /// GPU has finished (a frame or two behind the last submitted one): the
    /// graph's own passes (when built with timestamps) and those of nodes
    /// that time themselves, in recording order. `Ok(None)` while no timed
    /// frame has finished, and when nothing is timed. Call after
    /// submitting; to read a given frame, wait for the GPU first
    /// (`device.poll`).
    pub fn read_timings(
        &self,
        device: &wgpu::Device,
    ) -> Result<Option<Vec<PassTiming>>, GraphError> {
        // Every self-timing node is read each call, so its ring keeps moving.
        let mut node_times = std::collections::HashMap::new();
        for &i in &self.plan.order {
            let node = &self.nodes[i];
            node_times.insert(node.name(), node.own_timings(device)?);
        }
        let (own, recorded) = match &self.timer {
            Some(t) => match t.read(device)? {
                Some((frame, ms)) => match self.timed_frames.iter().find(|(f, _)| *f == frame) {
                    Some((_, passes)) => (ms, passes.as_slice()),
                    None => return Ok(None),
                },
                None => return Ok(None),
            },
            None => (Vec::new(), self.recorded.as_slice()),
        };
        let mut out = Vec::new();
        for p in recorded {
            let ms = match p.query {
                Some(q) => own.get(q as usize).copied(),
                None => node_times
                    .get(p.node)
                    .and_then(|t| t.iter().find(|(label, _)| *label == p.pass))
                    .map(|t| t.1),
            };
            if let Some(ms) = ms {
                out.push(PassTiming {
                    node: p.node,
                    pass: p.pass.clone(),
                    ms,
                });
            }
        }
        Ok((!out.is_empty()).then_some(out))
    }
}
