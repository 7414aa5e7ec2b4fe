//! From a scene's [`Effects`] to a graph: every built-in node is registered,
//! each composite declares only the reads its effects call for, and the
//! output is chosen by the effects and the requested view. Culling then
//! leaves out what the frame does not need: no SAO node without AO, no bent
//! normals without environment lighting that reads them, one composite.

use crate::names::{DEBUG_VIEW, LIT, SHADED};
use crate::nodes::{DebugMode, DebugView, DepthPrepass, EnvLighting, PlainShading, SaoEffect};
use crate::{Graph, GraphError, GraphOptions, Node};
use sao::{DepthConvention, SaoDescriptor, SaoSettings};
use sao_scene::effects::{Effects, Environment, EnvironmentEffect};

/// What the graph's final output shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FinalView {
    /// The scene lit as its effects say (environment lighting if declared,
    /// else the plain shading, with AO if declared).
    #[default]
    Shaded,
    /// Debug: SAO visibility (runs SAO even when the effects do not ask for AO).
    Ao,
    /// Debug: bent normals (runs SAO with bent normals).
    BentNormals,
    /// Debug: prepass normals.
    Normals,
}

impl FinalView {
    /// Every view.
    pub const ALL: [FinalView; 4] = [Self::Shaded, Self::Ao, Self::BentNormals, Self::Normals];

    /// A short label.
    pub fn label(self) -> &'static str {
        match self {
            Self::Shaded => "shaded (scene effects)",
            Self::Ao => "debug: AO",
            Self::BentNormals => "debug: bent normals",
            Self::Normals => "debug: normals",
        }
    }
}

/// How to build an effects graph.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectsConfig {
    /// The effects to render (the scene's, after the user's overrides).
    pub effects: Effects,
    /// What the output shows.
    pub view: FinalView,
    /// GPU timestamps for the graph's passes and the SAO node's (needs
    /// `TIMESTAMP_QUERY`; see [`EffectsConfig::timestamps_if_supported`]).
    pub timestamps: bool,
    /// Feed the prepass normals to SAO instead of reconstructing them from depth.
    pub sao_reads_normals: bool,
    /// The prepass's depth convention at build (the prepass follows the frame's camera).
    pub depth: DepthConvention,
    /// Feed SAO a second depth layer, which the prepass then renders with a
    /// depth peel at the SAO settings' separation: SAO also sees surfaces the
    /// first layer hides, at the cost of the peel and the second layer's
    /// linear depth, pyramid and taps.
    pub second_layer: bool,
}

impl EffectsConfig {
    /// `effects` shaded, no timestamps, normals from depth, reversed-Z.
    pub fn new(effects: Effects) -> Self {
        Self {
            effects,
            view: FinalView::Shaded,
            timestamps: false,
            sao_reads_normals: false,
            depth: DepthConvention::ReversedZ,
            second_layer: false,
        }
    }

    /// The same with timestamps on where `device` has `TIMESTAMP_QUERY`.
    pub fn timestamps_if_supported(mut self, device: &wgpu::Device) -> Self {
        self.timestamps = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        self
    }

    /// The resource the graph's output is.
    pub fn output(&self) -> &'static str {
        match self.view {
            FinalView::Shaded if self.effects.environment.is_some() => LIT,
            FinalView::Shaded => SHADED,
            _ => DEBUG_VIEW,
        }
    }
}

/// `base` with the AO radius the effects declare (`base` unchanged without AO).
pub fn sao_settings(effects: &Effects, base: SaoSettings) -> SaoSettings {
    SaoSettings {
        radius: effects.ao.map_or(base.radius, |ao| ao.radius),
        ..base
    }
}

/// Builds the graph for `config` (compiles every node's pipelines).
pub fn build(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    config: &EffectsConfig,
) -> Result<Graph, GraphError> {
    let e = &config.effects;
    let ao = e.ao.is_some();
    let bent = e.ao.is_some_and(|a| a.bent_normals);
    let env = e.environment.unwrap_or(EnvironmentEffect {
        environment: Environment::Sky,
        intensity: 1.0,
    });
    let debug = match config.view {
        FinalView::Ao => DebugMode::Ao,
        FinalView::BentNormals => DebugMode::BentNormals,
        FinalView::Shaded | FinalView::Normals => DebugMode::Normals,
    };
    let sao = SaoEffect::new(
        device,
        &SaoDescriptor {
            timestamps: config.timestamps,
            ..Default::default()
        },
        config.sao_reads_normals,
        bent || config.view == FinalView::BentNormals,
    )?
    .with_second_layer(config.second_layer);
    let nodes: Vec<Box<dyn Node>> = vec![
        Box::new(DepthPrepass::new(device, config.depth)),
        Box::new(sao),
        Box::new(EnvLighting::new(device, &env, ao, bent)),
        Box::new(PlainShading::new(device, ao)),
        Box::new(DebugView::new(device, debug)),
    ];
    Graph::new(
        device,
        queue,
        nodes,
        config.output(),
        GraphOptions {
            timestamps: config.timestamps,
        },
    )
}
