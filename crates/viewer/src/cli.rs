//! Command-line options of `sao-viewer`.

use std::path::PathBuf;

/// `sao-viewer [SCENE.glb] [options]`
#[derive(clap::Parser, Clone, Debug, Default)]
#[command(
    name = "sao-viewer",
    about = "Look at a glTF scene with and without SAO, node by node"
)]
pub struct Cli {
    /// A .gltf / .glb file; the procedural courtyard when absent.
    pub scene: Option<PathBuf>,
    /// Initial view: with-ao, without-ao, ao-only, split, depth, normals, mip,
    /// effects (the scene's declared effects through the render graph).
    #[arg(long, default_value = "with-ao")]
    pub view: String,
    /// Split view divider position, 0..1 from the left.
    #[arg(long, default_value_t = 0.5)]
    pub split: f32,
    /// Window width in points.
    #[arg(long, default_value_t = 1280.0)]
    pub width: f32,
    /// Window height in points.
    #[arg(long, default_value_t = 720.0)]
    pub height: f32,
    /// Render continuously, then after `--frames` frames print the median
    /// frame time, save a PNG here (if given) and exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// What `--screenshot` saves: `window` (the whole UI) or `view` (the render alone).
    #[arg(long, default_value = "window")]
    pub capture: String,
    /// Frames to render before measuring/saving (with `--screenshot` or `--bench`).
    #[arg(long, default_value_t = 30)]
    pub frames: u32,
    /// Like `--screenshot` without saving: print the median frame time and exit.
    #[arg(long)]
    pub bench: bool,
    /// Render resolution relative to the view's pixels, 0.25..=1. Default 1,
    /// or 0.5 on a CPU adapter (lavapipe), where a full-size view costs
    /// about 2x the frame time.
    #[arg(long)]
    pub render_scale: Option<f32>,
    /// Multiply the initial camera distance by this (e.g. 0.5 to get closer).
    #[arg(long, default_value_t = 1.0)]
    pub dolly: f64,
    /// Move the initial camera (eye and target) up by this many world units.
    #[arg(long, default_value_t = 0.0)]
    pub raise: f64,
    /// Show these nodes' AO only (by exact node name; repeatable).
    #[arg(long = "ao-only-node")]
    pub ao_only_nodes: Vec<String>,
    /// Hide these nodes (by exact node name; repeatable).
    #[arg(long = "hide-node")]
    pub hide_nodes: Vec<String>,
    /// Override the scene's declared effects, e.g. `ao=off`, `env=studio,bent=on`,
    /// `radius=0.5`, `none` (drop them), `env=off`.
    #[arg(long, default_value = "")]
    pub effects: String,
    /// Where SAO samples: full, half or quarter resolution.
    #[arg(long, default_value = "full")]
    pub resolution: String,
    /// AO method a scene starts with: sao, vertex (per-vertex disk AO,
    /// computed in the background on first use) or both (their product).
    #[arg(long, default_value = "sao")]
    pub ao_method: String,
    /// Budget mode: keep SAO under this many milliseconds per frame by choosing
    /// resolution and sample count from measured times.
    #[arg(long)]
    pub budget_ms: Option<f64>,
    /// Render a second depth layer (depth peel) for SAO: auto (the default:
    /// on, except for scenes over `CPU_SECOND_LAYER_MAX_TRIANGLES` on a CPU
    /// adapter), on or off.
    #[arg(long, default_value = "auto")]
    pub second_layer: String,
}

impl Cli {
    /// `--second-layer`: `Some(on)`, or `None` for auto.
    pub fn second_layer(&self) -> Result<Option<bool>, String> {
        match self.second_layer.as_str() {
            "auto" => Ok(None),
            "on" => Ok(Some(true)),
            "off" => Ok(Some(false)),
            other => Err(format!(
                "--second-layer: unknown value {other:?} (auto, on or off)"
            )),
        }
    }

    /// The overrides named by `--effects`.
    pub fn effects_override(&self) -> Result<sao_scene::effects::EffectsOverride, String> {
        sao_scene::effects::EffectsOverride::parse(&self.effects, "--effects")
            .map_err(|e| e.to_string())
    }

    /// The AO method named by `--ao-method`.
    pub fn ao_method(&self) -> Result<crate::AoMethod, crate::UnknownAoMethod> {
        self.ao_method.parse()
    }

    /// The resolution named by `--resolution`.
    pub fn resolution(&self) -> Result<sao::Resolution, String> {
        Ok(match self.resolution.as_str() {
            "full" => sao::Resolution::Full,
            "half" => sao::Resolution::Half,
            "quarter" => sao::Resolution::Quarter,
            other => {
                return Err(format!(
                    "unknown --resolution `{other}` (full, half or quarter)"
                ));
            }
        })
    }

    /// The view mode named by `--view`.
    pub fn view_mode(&self) -> Result<crate::ViewMode, String> {
        use crate::ViewMode as V;
        Ok(match self.view.as_str() {
            "with-ao" => V::WithAo,
            "without-ao" => V::WithoutAo,
            "ao-only" => V::AoOnly,
            "split" => V::Split,
            "depth" => V::LinearDepth,
            "normals" => V::Normals,
            "mip" => V::Mip,
            "effects" => V::SceneEffects,
            other => return Err(format!("unknown --view `{other}`")),
        })
    }
}
