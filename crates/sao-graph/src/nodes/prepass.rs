//! Depth prepass: writes `depth` (Depth32Float; kept even when unread, it is
//! the pass's depth attachment) and, when a node that runs reads them,
//! `normals` (view-space, Rgba16Float) in the same geometry pass, and
//! `second_depth` (the second depth layer) in a depth peel after it.
//! sao-scene's [`Prepass`] and [`Peel`] record them; the graph only provides
//! the targets.

use crate::names::{DEPTH, NORMALS, SECOND_DEPTH};
use crate::{EncodeContext, Node, NodeIo, PrepareContext, TextureDesc};
use sao::DepthConvention;
use sao_scene::gpu::NORMAL_FORMAT;
use sao_scene::peel::Peel;
use sao_scene::prepass::{Prepass, PrepassTargets};

const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const TARGET_USAGE: wgpu::TextureUsages = wgpu::TextureUsages::RENDER_ATTACHMENT
    .union(wgpu::TextureUsages::TEXTURE_BINDING)
    .union(wgpu::TextureUsages::COPY_SRC);

/// The scene's depth (+ normal) prepass. Follows the frame camera's depth
/// convention (pipelines rebuilt when it changes).
pub struct DepthPrepass {
    convention: DepthConvention,
    /// [depth only, depth + normals].
    passes: [Prepass; 2],
    normals_live: bool,
    /// The depth peel, built the first time a frame reads `second_depth`
    /// (and again when the convention changes).
    peel: Option<Peel>,
    second_live: bool,
}

fn build(device: &wgpu::Device, convention: DepthConvention) -> [Prepass; 2] {
    let reversed = convention == DepthConvention::ReversedZ;
    [false, true].map(|normals| Prepass::new(device, DEPTH_FORMAT, normals, reversed))
}

impl DepthPrepass {
    /// Compiles both variants for `convention`.
    pub fn new(device: &wgpu::Device, convention: DepthConvention) -> Self {
        Self {
            convention,
            passes: build(device, convention),
            normals_live: false,
            peel: None,
            second_live: false,
        }
    }

    /// Whether the last prepared frame renders the second depth layer.
    pub fn writes_second_layer(&self) -> bool {
        self.second_live
    }

    /// Whether the last prepared frame writes normals.
    pub fn writes_normals(&self) -> bool {
        self.normals_live
    }
}

impl Node for DepthPrepass {
    fn name(&self) -> &'static str {
        "depth prepass"
    }

    fn io(&self) -> NodeIo {
        NodeIo::default()
            .write_kept(DEPTH, TextureDesc::full(DEPTH_FORMAT, TARGET_USAGE))
            .write(NORMALS, TextureDesc::full(NORMAL_FORMAT, TARGET_USAGE))
            .write(SECOND_DEPTH, TextureDesc::full(DEPTH_FORMAT, TARGET_USAGE))
    }

    fn prepare(&mut self, cx: &PrepareContext<'_>) -> Result<(), crate::GraphError> {
        if cx.frame.camera.depth != self.convention {
            self.convention = cx.frame.camera.depth;
            self.passes = build(cx.device, self.convention);
            self.peel = None;
        }
        self.normals_live = cx.is_live(NORMALS);
        self.second_live = cx.is_live(SECOND_DEPTH);
        if self.second_live && self.peel.is_none() {
            self.peel = Some(Peel::new(cx.device, &self.passes[0]));
        }
        Ok(())
    }

    fn encode(&self, encoder: &mut wgpu::CommandEncoder, cx: &mut EncodeContext<'_>) {
        let (queue, frame, res) = (cx.queue, cx.frame, cx.resources);
        let Some(depth) = res.texture(DEPTH) else {
            return;
        };
        let targets = PrepassTargets {
            depth: depth.clone(),
            normals: res.texture(NORMALS).filter(|_| self.normals_live).cloned(),
        };
        let pass = &self.passes[usize::from(targets.normals.is_some())];
        let label = if targets.normals.is_some() {
            "depth+normal prepass"
        } else {
            "depth prepass"
        };
        let projection = frame.camera.projection_matrix(frame.width, frame.height);
        cx.bracketed(encoder, label, |e| {
            pass.encode(
                queue,
                e,
                frame.scene,
                &targets,
                &frame.view,
                projection,
                frame.visible,
            )
        });
        let second = res.texture(SECOND_DEPTH).filter(|_| self.second_live);
        if let (Some(peel), Some(second)) = (&self.peel, second) {
            let device = cx.device;
            cx.bracketed(encoder, "depth peel (second layer)", |e| {
                // The graph allocates both targets as this peel expects
                // (Depth32Float, one sample, the frame's size): no error.
                let _ = peel.encode(
                    device,
                    queue,
                    e,
                    frame.scene,
                    depth,
                    second,
                    &frame.view,
                    projection,
                    frame.sao.layer_separation_world(),
                    frame.visible,
                );
            });
        }
    }
}
