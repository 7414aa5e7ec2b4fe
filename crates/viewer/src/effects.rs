//! Scene-declared effects in the viewer: the effects a scene declares (code
//! for the procedural courtyard, sidecar TOML or glTF extras for a file),
//! the user's overrides (`--effects` and the panel), and the
//! [`ViewMode::SceneEffects`](crate::ViewMode::SceneEffects) view, which
//! renders them through a `sao_graph` graph so only the effects asked for run.

use crate::wgpu;
use sao_graph::{EffectsConfig, FrameInputs, Graph, GraphError, PassTiming};
use sao_scene::effects::{Effects, EffectsOverride};
use sao_scene::gpu::GpuScene;
use sao_scene::{Scene, View};
use std::path::Path;

/// What a scene declares, where that came from, and what is rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneEffects {
    /// The scene's own declaration.
    pub declared: Effects,
    /// Where it came from ("code", a file, or "default").
    pub origin: String,
    /// What the effects view renders: the declaration after the overrides.
    pub current: Effects,
}

impl SceneEffects {
    /// The procedural scene's effects, declared in code.
    pub fn procedural(scene: &Scene, cli: &EffectsOverride) -> Self {
        Self::new(
            Effects::for_procedural(&scene.name, scene),
            "code",
            scene,
            cli,
        )
    }

    /// A file's effects (sidecar, then extras, then the default). An error
    /// is returned with the default effects, for the window to show.
    pub fn for_file(path: &Path, scene: &Scene, cli: &EffectsOverride) -> (Self, Option<String>) {
        let sidecar = Effects::sidecar_path(path);
        match Effects::for_file(path, scene) {
            Ok(e) => {
                let origin = if sidecar.is_file() {
                    sidecar.display().to_string()
                } else {
                    format!("{} (extras or default)", path.display())
                };
                (Self::new(e, &origin, scene, cli), None)
            }
            Err(err) => (
                Self::new(Effects::default_for(scene), "default", scene, cli),
                Some(format!("effects: {err}")),
            ),
        }
    }

    fn new(declared: Effects, origin: &str, scene: &Scene, cli: &EffectsOverride) -> Self {
        Self {
            declared,
            origin: origin.to_string(),
            current: declared.with(cli, scene.ao_radius),
        }
    }
}

/// One pass the graph recorded, with its GPU time when the adapter has timestamps.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphPass {
    /// The node that recorded it.
    pub node: &'static str,
    /// Its label.
    pub pass: String,
    /// GPU milliseconds.
    pub ms: Option<f64>,
}

/// What the graph did in one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GraphFrame {
    /// Every recorded pass, in order.
    pub passes: Vec<GraphPass>,
    /// Nodes the graph culled.
    pub culled: Vec<&'static str>,
}

/// The graph for the current effects; rebuilt when they change.
pub(crate) struct EffectsRenderer {
    config: EffectsConfig,
    graph: Graph,
}

impl EffectsRenderer {
    /// Renders `effects` into `out` (Rgba8Unorm, `COPY_DST`) and waits.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        slot: &mut Option<Self>,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &GpuScene,
        effects: &Effects,
        view: View,
        camera: sao::SaoCamera,
        visible: &[bool],
        settings: sao::SaoSettings,
        second_layer: bool,
        out: &wgpu::Texture,
    ) -> Result<GraphFrame, GraphError> {
        let config = EffectsConfig {
            second_layer,
            ..EffectsConfig::new(*effects).timestamps_if_supported(device)
        };
        if slot.as_ref().is_none_or(|r| r.config != config) {
            *slot = Some(Self {
                graph: sao_graph::build(device, queue, &config)?,
                config,
            });
        }
        let graph = &mut slot.as_mut().expect("built above").graph;
        let frame = FrameInputs {
            scene,
            view,
            camera,
            width: out.width(),
            height: out.height(),
            visible,
            sao: settings,
        };
        graph.prepare(device, queue, &frame)?;
        let mut encoder = device.create_command_encoder(&Default::default());
        graph.encode(device, queue, &mut encoder, &frame);
        if let Some(texture) = graph.output().and_then(|o| o.texture.as_ref()) {
            encoder.copy_texture_to_texture(
                texture.as_image_copy(),
                out.as_image_copy(),
                out.size(),
            );
        }
        queue.submit([encoder.finish()]);
        let timings = graph.read_timings(device)?.unwrap_or_default();
        let ms = |p: &sao_graph::RecordedPass| {
            timings
                .iter()
                .find(|t: &&PassTiming| t.node == p.node && t.pass == p.pass)
                .map(|t| t.ms)
        };
        Ok(GraphFrame {
            passes: graph
                .recorded()
                .iter()
                .map(|p| GraphPass {
                    node: p.node,
                    pass: p.pass.clone(),
                    ms: ms(p),
                })
                .collect(),
            culled: graph.culled(),
        })
    }
}
