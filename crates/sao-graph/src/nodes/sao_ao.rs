//! SAO: reads `depth` (and `normals`, `second_depth` when configured), writes `ao` and, when
//! declared and read by a node that runs, `bent_normals`. Wraps
//! [`sao::SaoNode`] unchanged: `prepare` validates and (re)allocates, `encode`
//! records its passes, and its textures are handed to the graph as they are.

use crate::names::{AO, BENT_NORMALS, DEPTH, NORMALS, SECOND_DEPTH};
use crate::{EncodeContext, GraphError, Node, NodeIo, PrepareContext, Resource};
use sao::{NormalEncoding, NormalInput, SaoDescriptor, SaoInputs, SaoNode};

/// The SAO node as a graph node.
pub struct SaoEffect {
    node: SaoNode,
    read_normals: bool,
    read_second: bool,
    declare_bent: bool,
    bent_live: bool,
}

impl SaoEffect {
    /// Builds the SaoNode (its base pipelines; its first prepare compiles
    /// the variants it runs). `read_normals`: feed it the prepass normals
    /// instead of reconstructing them from depth;
    /// `declare_bent`: offer `bent_normals` (computed only when read).
    pub fn new(
        device: &wgpu::Device,
        desc: &SaoDescriptor,
        read_normals: bool,
        declare_bent: bool,
    ) -> Result<Self, GraphError> {
        Ok(Self {
            node: SaoNode::new(device, desc).map_err(|source| GraphError::Sao {
                node: "sao",
                source,
            })?,
            read_normals,
            read_second: false,
            declare_bent,
            bent_live: false,
        })
    }

    /// The same node reading the second depth layer (`second_depth`, which
    /// the prepass then peels) when `on`.
    pub fn with_second_layer(mut self, on: bool) -> Self {
        self.read_second = on;
        self
    }

    /// The wrapped node (for its debug textures and state).
    pub fn sao(&self) -> &SaoNode {
        &self.node
    }

    /// Whether the last prepared frame asked the node for bent normals.
    pub fn computes_bent_normals(&self) -> bool {
        self.bent_live
    }
}

impl Node for SaoEffect {
    fn name(&self) -> &'static str {
        "sao"
    }

    fn io(&self) -> NodeIo {
        let io = NodeIo::default()
            .read(DEPTH)
            .read_if(self.read_normals, NORMALS)
            .read_if(self.read_second, SECOND_DEPTH)
            .write_owned(AO);
        if self.declare_bent {
            io.write_owned(BENT_NORMALS)
        } else {
            io
        }
    }

    fn prepare(&mut self, cx: &PrepareContext<'_>) -> Result<(), GraphError> {
        let res = cx.resources;
        let missing = |resource| GraphError::NotProvided {
            node: "depth prepass",
            resource,
        };
        let depth = res.texture(DEPTH).ok_or(missing(DEPTH))?;
        let normals = if self.read_normals {
            Some(NormalInput {
                texture: res.texture(NORMALS).ok_or(missing(NORMALS))?,
                encoding: NormalEncoding::Signed,
                space: sao::NormalSpace::View,
            })
        } else {
            None
        };
        self.bent_live = self.declare_bent && cx.is_live(BENT_NORMALS);
        let settings = sao::SaoSettings {
            bent_normals: self.bent_live,
            ..cx.frame.sao
        };
        self.node
            .prepare(
                cx.device,
                cx.queue,
                &SaoInputs {
                    depth,
                    normals,
                    second_layer: if self.read_second {
                        Some(res.texture(SECOND_DEPTH).ok_or(missing(SECOND_DEPTH))?)
                    } else {
                        None
                    },
                },
                &cx.frame.camera,
                &settings,
            )
            .map_err(|source| GraphError::Sao {
                node: "sao",
                source,
            })
    }

    fn provide(&self, resource: &str) -> Option<Resource> {
        match resource {
            AO => Some(Resource {
                texture: Some(self.node.output_texture().clone()),
                view: self.node.output().clone(),
            }),
            BENT_NORMALS => self.node.bent_normals().map(|view| Resource {
                texture: self.node.bent_normals_texture().cloned(),
                view: view.clone(),
            }),
            _ => None,
        }
    }

    fn encode(&self, encoder: &mut wgpu::CommandEncoder, cx: &mut EncodeContext<'_>) {
        for pass in self.node.passes() {
            cx.note(pass.label());
        }
        self.node.encode(encoder);
    }

    fn own_timings(&self, device: &wgpu::Device) -> Result<Vec<(String, f64)>, GraphError> {
        let timings = self
            .node
            .read_timings(device)
            .map_err(|source| GraphError::Sao {
                node: "sao",
                source,
            })?;
        Ok(timings.map_or_else(Vec::new, |t| {
            t.passes
                .into_iter()
                .map(|(p, ms)| (p.label().to_string(), ms))
                .collect()
        }))
    }
}
