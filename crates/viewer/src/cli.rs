//! Command-line options of `sao-viewer`.

use std::path::PathBuf;

/// `sao-viewer [SCENE.glb] [options]`
#[derive(clap::Parser, Clone, Debug, Default)]
#[command(
    name = "sao-viewer",
    about = "Look at a glTF scene with and without SAO, node by node"
)]
pub struct Cli {
    /// A .gltf / .glb / .stl / .obj / .ply file, or a folder of STL, OBJ and
    /// PLY files (one node per file); the procedural courtyard when absent.
    pub scene: Option<PathBuf>,
    /// Initial view (effects: the scene's declared effects through the
    /// render graph).
    #[arg(long, value_enum, default_value_t = crate::ViewMode::WithAo)]
    pub view: crate::ViewMode,
    /// Split view divider position, 0..1 from the left.
    #[arg(long, default_value_t = 0.5)]
    pub split: f32,
    /// Window width in points (1..=16384).
    #[arg(long, default_value_t = 1280.0, value_parser = window_side)]
    pub width: f32,
    /// Window height in points (1..=16384).
    #[arg(long, default_value_t = 720.0, value_parser = window_side)]
    pub height: f32,
    /// Render continuously, then after `--frames` frames print the median
    /// frame time, save a PNG here (if given) and exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// What `--screenshot` saves: the whole UI or the render alone.
    #[arg(long, value_enum, default_value_t = Capture::Window)]
    pub capture: Capture,
    /// Render `--screenshot` offscreen at this width in pixels (1..=8192;
    /// the height follows the view's aspect), e.g. 4096 or twice the view;
    /// implies `--capture view`. `--view with-ao|without-ao` picks the shading.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=8192))]
    pub screenshot_width: Option<u32>,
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
    /// Draw a node (and its descendants) see-through: `NAME=OPACITY`, the
    /// opacity in 0..=1 (repeatable).
    #[arg(long = "opacity", value_parser = node_opacity)]
    pub opacities: Vec<(String, f32)>,
    /// A clipping plane: `AXIS:AT[:flip]`, the axis x, y or z, AT the
    /// position across the scene's bounds (0..=1), `flip` to keep the lower
    /// side (up to 3, e.g. `--clip z:0.5:flip`).
    #[arg(long = "clip", value_parser = clip_plane)]
    pub clips: Vec<crate::ClipSetting>,
    /// Override the scene's declared effects, e.g. `ao=off`, `env=studio,bent=on`,
    /// `radius=0.5`, `none` (drop them), `env=off`.
    #[arg(long, default_value = "")]
    pub effects: String,
    /// Where SAO samples.
    #[arg(long, value_enum, default_value_t = ResolutionArg::Full)]
    pub resolution: ResolutionArg,
    /// AO method a scene starts with: sao, vertex (per-vertex disk AO,
    /// computed in the background on first use) or both (their product).
    #[arg(long, value_enum, default_value_t = crate::AoMethod::Sao)]
    pub ao_method: crate::AoMethod,
    /// Budget mode: keep SAO under this many milliseconds per frame by choosing
    /// resolution and sample count from measured times.
    #[arg(long)]
    pub budget_ms: Option<f64>,
    /// Render a second depth layer (depth peel) for SAO: auto (the default:
    /// on, except for scenes over `CPU_SECOND_LAYER_MAX_TRIANGLES` on a CPU
    /// adapter), on or off.
    #[arg(long, value_enum, default_value_t = SecondLayerArg::Auto)]
    pub second_layer: SecondLayerArg,
}

/// `--capture`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Capture {
    /// The whole window, UI included.
    #[default]
    Window,
    /// The rendered view alone.
    View,
}

/// `--resolution`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ResolutionArg {
    /// Every pixel.
    #[default]
    Full,
    /// Half width and height, upsampled.
    Half,
    /// Quarter width and height, upsampled.
    Quarter,
}

/// `--second-layer`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SecondLayerArg {
    /// On, except for large scenes on a CPU adapter.
    #[default]
    Auto,
    /// Always.
    On,
    /// Never.
    Off,
}

/// `NAME=OPACITY` with the opacity in 0..=1.
fn node_opacity(s: &str) -> Result<(String, f32), String> {
    let (name, value) = s
        .rsplit_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=OPACITY"))?;
    let v: f32 = value
        .parse()
        .map_err(|e| format!("opacity `{value}`: {e}"))?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!("opacity {v} is outside 0..=1"));
    }
    Ok((name.to_string(), v))
}

/// `AXIS:AT[:flip]`.
fn clip_plane(s: &str) -> Result<crate::ClipSetting, String> {
    let mut parts = s.split(':');
    let axis = match parts.next().map(str::to_ascii_lowercase).as_deref() {
        Some("x") => crate::ClipAxis::X,
        Some("y") => crate::ClipAxis::Y,
        Some("z") => crate::ClipAxis::Z,
        _ => return Err(format!("`{s}`: the axis is x, y or z")),
    };
    let at: f64 = parts
        .next()
        .ok_or_else(|| format!("`{s}` is not AXIS:AT[:flip]"))?
        .parse()
        .map_err(|e| format!("`{s}`: position: {e}"))?;
    if !(0.0..=1.0).contains(&at) {
        return Err(format!("`{s}`: the position {at} is outside 0..=1"));
    }
    let flip = match parts.next() {
        None => false,
        Some("flip") => true,
        Some(other) => return Err(format!("`{s}`: `{other}` is not `flip`")),
    };
    if parts.next().is_some() {
        return Err(format!("`{s}` is not AXIS:AT[:flip]"));
    }
    Ok(crate::ClipSetting {
        enabled: true,
        axis,
        at,
        flip,
        ..Default::default()
    })
}

/// A window side in points: finite, 1..=16384.
fn window_side(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && (1.0..=16384.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is not a window side in points (1..=16384)"))
    }
}

impl Cli {
    /// `--second-layer`: `Some(on)`, or `None` for auto.
    pub fn second_layer(&self) -> Option<bool> {
        match self.second_layer {
            SecondLayerArg::Auto => None,
            SecondLayerArg::On => Some(true),
            SecondLayerArg::Off => Some(false),
        }
    }

    /// The overrides named by `--effects`.
    pub fn effects_override(&self) -> Result<sao_scene::effects::EffectsOverride, String> {
        sao_scene::effects::EffectsOverride::parse(&self.effects, "--effects")
            .map_err(|e| e.to_string())
    }

    /// The resolution named by `--resolution`.
    pub fn resolution(&self) -> sao::Resolution {
        match self.resolution {
            ResolutionArg::Full => sao::Resolution::Full,
            ResolutionArg::Half => sao::Resolution::Half,
            ResolutionArg::Quarter => sao::Resolution::Quarter,
        }
    }
}
