//! [`ViewerApp`]: all of the viewer's state (scene, node tree, camera, SAO
//! settings, view options, timings, errors) and the per-frame flow: take
//! finished loads, draw the panels, render the view when anything it depends
//! on changed (or continuously), and hand the image to egui.

use crate::browser::FileBrowser;
use crate::camera::CameraController;
use crate::clip::ClipSetting;
use crate::effects::{GraphFrame, SceneEffects};
use crate::nodes::{NodeMode, NodeTree};
use crate::render::{FrameParams, RenderError, Renderer, ViewMode};
use crate::timings::Timings;
use crate::vertex_ao::{AoMethod, SceneKey, VertexAoJobs, VertexAoStatus};
use crate::{egui, egui_wgpu, wgpu};
use sao::SaoSettings;
use sao_scene::effects::{Effects, EffectsOverride};
use sao_scene::{Scene, View};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::time::Instant;

/// How the view is drawn (besides the SAO settings).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// What the view shows.
    pub mode: ViewMode,
    /// Split view divider, fraction of the width from the left.
    pub split: f32,
    /// Mip level shown by [`ViewMode::Mip`].
    pub mip: u32,
    /// Feed the prepass's normals to the node instead of reconstructing them.
    pub prepass_normals: bool,
    /// Render a second depth layer (depth peel) and feed it to the node.
    pub second_layer: bool,
    /// Render resolution relative to the view's size in pixels (0.25..=1);
    /// the app starts at 1, or [`CPU_RENDER_SCALE`] on a CPU adapter.
    pub render_scale: f32,
    /// Render every frame (for live timings) instead of only on change.
    pub continuous: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            mode: ViewMode::WithAo,
            split: 0.5,
            mip: 2,
            prepass_normals: false,
            second_layer: true,
            render_scale: 1.0,
            continuous: false,
        }
    }
}

/// An offscreen screenshot's resolution and shading
/// ([`ViewerApp::save_screenshot`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShotOptions {
    /// Width in pixels (1..=8192, the device's texture limit); the height
    /// follows the view's aspect. 0: the view's own size.
    pub width: u32,
    /// Shaded with AO (`true`) or without (`false`); `None`: the view's mode.
    pub with_ao: Option<bool>,
}

/// Everything a rendered frame depends on: render again only when it changes.
#[derive(Clone, Debug, PartialEq)]
struct FrameKey {
    scene: u64,
    view: View,
    settings: SaoSettings,
    drawn: Vec<bool>,
    ao_only: Vec<bool>,
    tints: Vec<[f32; 4]>,
    opacity: Vec<f32>,
    clip: [ClipSetting; 3],
    options: ViewOptions,
    size: [u32; 2],
    effects: Effects,
    /// The method drawn (SAO until the scene's vertex AO is attached).
    ao_method: AoMethod,
}

/// The render scale a CPU adapter (lavapipe) starts with: at 1280x720 it
/// takes the courtyard's frame from about 150 to about 70 ms on a 2-core
/// machine. The view options' slider and `--render-scale` change it.
pub const CPU_RENDER_SCALE: f32 = 0.5;

/// Above this many triangles a scene starts without the second depth layer on
/// a CPU adapter: the depth peel redraws every triangle with a fragment-shader
/// discard, which lavapipe cannot depth-test early. Measured with the dev build
/// under Xvfb (`sao-viewer [SCENE] --bench --frames 30 --second-layer off|on`,
/// render scale 0.5, 2-core Intel Xeon): the courtyard (6,252 triangles)
/// renders in 50.2 ms without and 67.8 ms with it, the medical body (1,021,248
/// triangles) in 224.0 and 399.6 ms. Everywhere else it starts on: on the body
/// it takes the RMSE against the truth from 0.167 to 0.110, which no tap count
/// reaches with one layer.
pub const CPU_SECOND_LAYER_MAX_TRIANGLES: usize = 250_000;

/// Whether a scene starts with the second depth layer: always on a GPU, and on
/// a CPU adapter up to [`CPU_SECOND_LAYER_MAX_TRIANGLES`].
pub fn second_layer_by_default(cpu_adapter: bool, triangles: usize) -> bool {
    !cpu_adapter || triangles <= CPU_SECOND_LAYER_MAX_TRIANGLES
}

/// A `--screenshot` / `--bench` run: render continuously, then report and exit.
pub(crate) struct AutoRun {
    pub frames: u32,
    pub path: Option<PathBuf>,
    pub window: bool,
    counted: u32,
    requested: bool,
    done: Arc<AtomicBool>,
}

/// A finished background load: the scene, its effects and an effects error to show.
type LoadResult = Result<(Scene, SceneEffects, Option<String>), String>;

/// The viewer: state plus [`ViewerApp::ui`].
pub struct ViewerApp {
    device: wgpu::Device,
    queue: wgpu::Queue,
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    pub(crate) adapter: String,
    pub(crate) scene: Scene,
    scene_generation: u64,
    pub(crate) nodes: NodeTree,
    pub(crate) camera: CameraController,
    pub(crate) settings: SaoSettings,
    /// Budget mode: picks resolution and samples each frame (None: off).
    pub(crate) budget: Option<sao::SaoBudget>,
    /// The budget the UI edits, milliseconds.
    pub(crate) budget_ms: f64,
    pub(crate) options: ViewOptions,
    /// The AO method the user chose for this scene.
    pub(crate) ao_method: AoMethod,
    /// What a new scene starts with (`--ao-method`, else SAO).
    ao_method_default: AoMethod,
    vertex_ao: VertexAoJobs,
    /// The scene generation whose vertex AO is attached to the renderer.
    vertex_ao_attached: Option<u64>,
    pub(crate) effects: SceneEffects,
    effects_cli: EffectsOverride,
    renderer: Option<Renderer>,
    /// Whether the view texture exists and the blit shows it.
    shown: bool,
    pub(crate) timings: Timings,
    pub(crate) error: Option<String>,
    pub(crate) render_error: Option<String>,
    pub(crate) notice: Option<String>,
    loading: Option<(PathBuf, Receiver<LoadResult>)>,
    pub(crate) browser: FileBrowser,
    pub(crate) screenshot_path: String,
    /// The offscreen screenshot's options (the toolbar's width and AO box).
    pub(crate) shot: ShotOptions,
    /// The clipping planes.
    pub(crate) clip: [ClipSetting; 3],
    /// The plane (0..3) the view's Ctrl-drag and Ctrl-click act on.
    pub(crate) clip_target: usize,
    /// A plain click in the view picks through see-through nodes (Alt-click: the other way).
    pub(crate) pick_through: bool,
    /// A Ctrl-drag of a plane in progress: the plane as it was when it
    /// began, and where the pointer was then (points).
    clip_drag: Option<(ClipSetting, egui::Pos2)>,
    last_key: Option<FrameKey>,
    last_frame_start: Option<Instant>,
    pub(crate) view_rect: Option<egui::Rect>,
    pub(crate) render_size: [u32; 2],
    /// A node whose row the scene panel scrolls to on its next frame.
    pub(crate) scroll_to_node: Option<usize>,
    /// Rows the scene panel laid out in its last frame.
    pub(crate) rows_laid_out: usize,
    auto: Option<AutoRun>,
    node_directives: (Vec<String>, Vec<String>),
    /// `--opacity NAME=VALUE` directives.
    opacity_directives: Vec<(String, f32)>,
    /// Whether the SAO node ran in the last rendered frame.
    sao_ran: bool,
    /// The last frame's wall ms without (`[0]`) and with (`[1]`) the second
    /// depth layer, for the settings panel's cost line, in the view mode
    /// `layer_ms_mode` (a mode change starts them afresh).
    pub(crate) layer_ms: [Option<f64>; 2],
    layer_ms_mode: ViewMode,
    /// The adapter is a CPU (lavapipe): large scenes start without the second layer.
    cpu_adapter: bool,
    /// `--second-layer on|off`; `None` (auto): [`second_layer_by_default`].
    second_layer_choice: Option<bool>,
    dolly: f64,
    raise: f64,
}

impl ViewerApp {
    /// A viewer on egui's device, showing the procedural courtyard; `scene`
    /// starts loading in the background (the courtyard stays until it is in).
    /// The device should come from [`crate::wgpu_setup`]; an unsupported
    /// adapter is reported in the window, not by a panic.
    pub fn new(render_state: &egui_wgpu::RenderState, scene: Option<PathBuf>) -> Self {
        let courtyard = sao_scene::procedural::courtyard();
        crate::blit::ViewBlit::install(render_state);
        let info = render_state.adapter.get_info();
        let adapter = format!("{} ({}, {:?})", info.name, info.driver, info.backend);
        let options = ViewOptions {
            render_scale: if info.device_type == wgpu::DeviceType::Cpu {
                CPU_RENDER_SCALE
            } else {
                1.0
            },
            ..ViewOptions::default()
        };
        let mut error = None;
        let renderer = match sao::SaoNode::check_support(&render_state.adapter)
            .map_err(RenderError::from)
            .and_then(|()| Renderer::new(&render_state.device, &courtyard))
        {
            Ok(r) => Some(r),
            Err(e) => {
                error = Some(format!("cannot run SAO on {adapter}: {e}"));
                None
            }
        };
        let mut app = Self {
            device: render_state.device.clone(),
            queue: render_state.queue.clone(),
            egui_renderer: render_state.renderer.clone(),
            adapter,
            nodes: NodeTree::new(&courtyard),
            camera: CameraController::new(&courtyard),
            settings: SaoSettings {
                radius: courtyard.ao_radius,
                ..Default::default()
            },
            budget: None,
            budget_ms: 100.0,
            effects: SceneEffects::procedural(&courtyard, &EffectsOverride::default()),
            effects_cli: EffectsOverride::default(),
            scene: courtyard,
            scene_generation: 0,
            options,
            ao_method: AoMethod::Sao,
            ao_method_default: AoMethod::Sao,
            vertex_ao: VertexAoJobs::default(),
            vertex_ao_attached: None,
            renderer,
            shown: false,
            timings: Timings::default(),
            error,
            render_error: None,
            notice: None,
            loading: None,
            browser: FileBrowser::default(),
            screenshot_path: "sao_viewer.png".into(),
            shot: ShotOptions::default(),
            clip: [ClipSetting::default(); 3],
            clip_target: 0,
            clip_drag: None,
            pick_through: false,
            last_key: None,
            last_frame_start: None,
            view_rect: None,
            render_size: [0, 0],
            scroll_to_node: None,
            rows_laid_out: 0,
            auto: None,
            node_directives: Default::default(),
            opacity_directives: Vec::new(),
            sao_ran: false,
            layer_ms: [None; 2],
            layer_ms_mode: ViewMode::WithAo,
            cpu_adapter: info.device_type == wgpu::DeviceType::Cpu,
            second_layer_choice: None,
            dolly: 1.0,
            raise: 0.0,
        };
        if let Some(path) = scene {
            app.load(path);
        }
        app
    }

    /// Applies the command line: initial view, split, per-node modes, and a
    /// `--screenshot`/`--bench` run.
    pub fn apply_cli(&mut self, cli: &crate::Cli) -> Result<(), String> {
        self.options.mode = cli.view;
        self.ao_method_default = cli.ao_method;
        self.ao_method = self.ao_method_default;
        self.effects_cli = cli.effects_override()?;
        self.effects.current = self
            .effects
            .declared
            .with(&self.effects_cli, self.scene.ao_radius);
        if let Some(ao) = self.effects.current.ao {
            self.settings.radius = ao.radius;
        }
        self.options.split = cli.split.clamp(0.0, 1.0);
        if let Some(scale) = cli.render_scale {
            self.options.render_scale = scale.clamp(0.25, 1.0);
        }
        self.settings.resolution = cli.resolution();
        self.second_layer_choice = cli.second_layer();
        self.options.second_layer = self.second_layer_choice.unwrap_or_else(|| {
            second_layer_by_default(self.cpu_adapter, self.scene.triangle_count())
        });
        if let Some(ms) = cli.budget_ms {
            self.set_budget(Some(ms))?;
        }
        self.node_directives = (cli.ao_only_nodes.clone(), cli.hide_nodes.clone());
        self.opacity_directives.clone_from(&cli.opacities);
        if cli.clips.len() > self.clip.len() {
            return Err(format!(
                "{} --clip planes, at most {}",
                cli.clips.len(),
                self.clip.len()
            ));
        }
        for (slot, c) in self.clip.iter_mut().zip(&cli.clips) {
            *slot = *c;
        }
        if let Some(w) = cli.screenshot_width {
            self.shot.width = w;
        }
        if !(cli.dolly.is_finite() && cli.dolly > 0.0) {
            return Err(format!("--dolly must be > 0 (got {})", cli.dolly));
        }
        self.dolly = cli.dolly;
        self.raise = cli.raise;
        self.apply_node_directives();
        self.camera.distance *= self.dolly;
        self.camera.target.y += self.raise;
        if cli.screenshot.is_some() || cli.bench {
            let window =
                cli.capture == crate::cli::Capture::Window && cli.screenshot_width.is_none();
            self.auto = Some(AutoRun {
                frames: cli.frames.max(1),
                path: cli.screenshot.clone(),
                window,
                counted: 0,
                requested: false,
                done: Arc::new(AtomicBool::new(false)),
            });
        }
        Ok(())
    }

    /// Starts loading a scene (a glTF, an STL, OBJ or PLY file, or a folder
    /// of those: `sao_scene::load_scene`) in a background thread. On failure the error is
    /// shown and the current scene stays.
    pub fn load(&mut self, path: PathBuf) {
        let (tx, rx) = std::sync::mpsc::channel();
        let p = path.clone();
        let cli = self.effects_cli;
        std::thread::spawn(move || {
            let loaded = sao_scene::load_scene(&p)
                .map_err(|e| e.to_string())
                .map(|scene| {
                    let (effects, error) = SceneEffects::for_file(&p, &scene, &cli);
                    (scene, effects, error)
                });
            let _ = tx.send(loaded);
        });
        self.notice = Some(format!("loading {} …", path.display()));
        self.loading = Some((path, rx));
    }

    /// Whether a load is in flight.
    pub fn is_loading(&self) -> bool {
        self.loading.is_some()
    }

    /// Frames of temporal accumulation behind the current picture (0 when off).
    pub fn temporal_frames(&self) -> u64 {
        self.renderer.as_ref().map_or(0, Renderer::temporal_frames)
    }

    /// The load error shown in the window, if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// The scene shown.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The node tree (visibility and mode per node).
    pub fn nodes_mut(&mut self) -> &mut NodeTree {
        &mut self.nodes
    }

    /// View options.
    pub fn options_mut(&mut self) -> &mut ViewOptions {
        &mut self.options
    }

    /// The SAO settings.
    pub fn settings_mut(&mut self) -> &mut SaoSettings {
        &mut self.settings
    }

    /// The file browser's path box.
    pub fn browser_path_mut(&mut self) -> &mut String {
        &mut self.browser.path
    }

    /// The last rendered frame's size in pixels (the view's size times the
    /// render scale).
    pub fn render_size(&self) -> [u32; 2] {
        self.render_size
    }

    /// Where the last frame's view was drawn, in points.
    pub fn view_rect(&self) -> Option<egui::Rect> {
        self.view_rect
    }

    /// Rows the scene panel laid out in its last frame (only those in
    /// view: the list is virtualised).
    pub fn rows_laid_out(&self) -> usize {
        self.rows_laid_out
    }

    /// The node tree (read only).
    pub fn nodes(&self) -> &NodeTree {
        &self.nodes
    }

    /// Selects the node a click at pixel (`x`, `y`) of the last rendered
    /// frame picks: the nearest one drawn there, see-through or opaque
    /// (`through` false), or the first opaque one behind any see-through
    /// ones (`through` true); reveals and scrolls to its row, and returns it.
    /// Sky or a pixel outside the frame clears the selection. A readback
    /// failure is shown in the status line. The view's click picks with
    /// `through` as the scene panel's "pick through" box says, Alt-click
    /// the other way.
    pub fn pick_with(&mut self, x: u32, y: u32, through: bool) -> Option<usize> {
        let picked = match self
            .renderer
            .as_mut()?
            .pick(&self.device, &self.queue, x, y, through)
        {
            Ok(p) => p,
            Err(e) => {
                self.notice = Some(format!("picking failed: {e}"));
                return None;
            }
        };
        self.nodes.select_only(picked);
        if let Some(i) = picked {
            self.nodes.set_search("");
            self.nodes.reveal(i);
            self.scroll_to_node = Some(i);
            self.notice = Some(format!("picked {}", self.nodes.names[i]));
        }
        picked
    }

    /// [`ViewerApp::pick_with`] the nearest node (see-through ones included).
    pub fn pick(&mut self, x: u32, y: u32) -> Option<usize> {
        self.pick_with(x, y, false)
    }

    /// Whether a plain click in the view picks through see-through nodes
    /// (the scene panel's box; Alt-click does the other).
    pub fn pick_through_mut(&mut self) -> &mut bool {
        &mut self.pick_through
    }

    /// Points the camera at the selected nodes (with their descendants),
    /// from the current direction; nothing selected or no geometry: no change.
    pub fn frame_selection(&mut self) {
        let mut bounds: Option<(glam::Vec3, glam::Vec3)> = None;
        for i in self.nodes.selection_subtrees() {
            for &p in &self.scene.objects[i].positions {
                bounds = Some(bounds.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))));
            }
        }
        if let Some((lo, hi)) = bounds {
            let o = self.scene.origin;
            self.camera
                .frame_bounds(o + lo.as_dvec3(), o + hi.as_dvec3());
        }
    }

    /// Frames rendered so far.
    pub fn frames_rendered(&self) -> u64 {
        self.timings.frames()
    }

    /// Whether the per-pixel vertex-AO target exists (only after a frame drew vertex AO).
    pub fn vertex_ao_target_allocated(&self) -> bool {
        self.renderer
            .as_ref()
            .is_some_and(Renderer::vertex_ao_target_allocated)
    }

    /// Whether the SAO node ran in the last rendered frame (not where the view
    /// shows vertex AO alone, or no AO).
    pub fn sao_ran_last_frame(&self) -> bool {
        self.sao_ran
    }

    /// How many times the SAO node was built (1 for the app's lifetime).
    pub fn node_builds(&self) -> u32 {
        self.renderer.as_ref().map_or(0, Renderer::node_builds)
    }

    /// Turns budget mode on with `ms` milliseconds (`None`: off). A bad
    /// budget (zero, negative, NaN, under 0.01 ms) is refused with the
    /// node's error and leaves the mode as it was.
    pub fn set_budget(&mut self, ms: Option<f64>) -> Result<(), String> {
        match ms {
            None => self.budget = None,
            Some(ms) => {
                let [w, h] = self.render_size;
                match &mut self.budget {
                    Some(b) => b.set_budget(ms),
                    None => sao::SaoBudget::new(ms, w, h).map(|b| self.budget = Some(b)),
                }
                .map_err(|e| e.to_string())?;
                self.budget_ms = ms;
            }
        }
        Ok(())
    }

    /// The rung budget mode runs (None when off).
    pub fn budget_rung(&self) -> Option<sao::BudgetRung> {
        self.budget.as_ref().map(sao::SaoBudget::rung)
    }

    /// The settings the next frame uses: the user's, or budget mode's choice
    /// (with temporal accumulation on, a still view's taps spread over the
    /// history: `SaoBudget::settings_with_history`).
    pub(crate) fn frame_settings(&mut self) -> SaoSettings {
        let view = self.camera.view().view_matrix();
        let still = self
            .renderer
            .as_ref()
            .map_or(0, |r| r.still_frames_if(&view));
        match &mut self.budget {
            Some(b) => b.settings_with_history(&self.settings, still),
            None => self.settings,
        }
    }

    /// The scene's declared effects and what the effects view renders.
    pub fn effects(&self) -> &SceneEffects {
        &self.effects
    }

    /// The effects the effects view renders (the user's override).
    pub fn effects_mut(&mut self) -> &mut Effects {
        &mut self.effects.current
    }

    /// What the render graph recorded in the last effects-view frame.
    pub fn last_graph_frame(&self) -> Option<&GraphFrame> {
        self.timings.last().and_then(|s| s.graph.as_ref())
    }

    /// Shows `scene` (replacing the current one) with the effects its name
    /// declares in code (the default for other names); resets camera, nodes
    /// and the radius to the scene's.
    pub fn set_scene(&mut self, scene: Scene) {
        let effects = SceneEffects::procedural(&scene, &self.effects_cli);
        self.set_scene_with_effects(scene, effects);
    }

    fn set_scene_with_effects(&mut self, scene: Scene, effects: SceneEffects) {
        if let Some(r) = &mut self.renderer
            && let Err(e) = r.set_scene(&self.device, &scene)
        {
            // The current scene stays on screen; the new one is dropped.
            self.error = Some(format!("cannot show {}: {e}", scene.name));
            return;
        }
        self.nodes = NodeTree::new(&scene);
        self.camera = CameraController::new(&scene);
        self.camera.distance *= self.dolly;
        self.camera.target.y += self.raise;
        self.settings.radius = effects.current.ao.map_or(scene.ao_radius, |ao| ao.radius);
        self.options.second_layer = self
            .second_layer_choice
            .unwrap_or_else(|| second_layer_by_default(self.cpu_adapter, scene.triangle_count()));
        self.layer_ms = [None; 2];
        self.effects = effects;
        self.scene = scene;
        self.scene_generation += 1;
        self.ao_method = self.ao_method_default;
        self.vertex_ao_attached = None;
        self.apply_node_directives();
    }

    /// The AO method chosen for this scene (what the view shows once its
    /// vertex AO is in; SAO until then).
    pub fn ao_method(&self) -> AoMethod {
        self.ao_method
    }

    /// Chooses the AO method for this scene; vertex AO starts computing in
    /// the background on the next frame if it is not cached.
    pub fn set_ao_method(&mut self, method: AoMethod) {
        self.ao_method = method;
    }

    /// The method the view draws now: the chosen one, or SAO while the
    /// scene's vertex AO is computing or failed.
    pub fn drawn_ao_method(&self) -> AoMethod {
        if self.vertex_ao_attached == Some(self.scene_generation) {
            self.ao_method
        } else {
            AoMethod::Sao
        }
    }

    /// Where the current scene's vertex AO stands.
    pub fn vertex_ao_status(&self) -> VertexAoStatus {
        self.vertex_ao.status(SceneKey::of(&self.scene))
    }

    /// The chosen method needs vertex AO that is neither attached nor failed.
    fn vertex_ao_pending(&self) -> bool {
        self.ao_method.needs_vertex_ao()
            && self.vertex_ao_attached != Some(self.scene_generation)
            && !matches!(self.vertex_ao_status(), VertexAoStatus::Failed(_))
    }

    /// Whether a vertex AO computation (for this or an earlier scene) is running.
    pub(crate) fn vertex_ao_busy(&self) -> bool {
        self.vertex_ao.busy()
    }

    /// Starts the scene's vertex AO when the chosen method needs it, takes
    /// finished results and attaches the current scene's to the renderer.
    fn drive_vertex_ao(&mut self, ctx: &egui::Context) {
        self.vertex_ao.poll();
        if !self.ao_method.needs_vertex_ao() {
            return;
        }
        let key = SceneKey::of(&self.scene);
        match self.vertex_ao.status(key) {
            VertexAoStatus::NotComputed => self.vertex_ao.request(&self.scene),
            VertexAoStatus::Ready(ao) if self.vertex_ao_attached != Some(self.scene_generation) => {
                if let Some(r) = &mut self.renderer {
                    match r.set_vertex_ao(&self.device, &ao.per_object) {
                        Ok(()) => self.vertex_ao_attached = Some(self.scene_generation),
                        Err(e) => self.vertex_ao.fail(key, e.to_string()),
                    }
                }
            }
            _ => {}
        }
        if self.vertex_ao.busy() {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
    }

    /// `--ao-only-node` / `--hide-node` / `--opacity` names that exist in this scene.
    fn apply_node_directives(&mut self) {
        let (ao_only, hidden) = &self.node_directives;
        for (names, mode) in [(ao_only, NodeMode::AoOnly), (hidden, NodeMode::Hidden)] {
            for name in names {
                if let Some(i) = self.nodes.find(name) {
                    self.nodes.set_mode_recursive(i, mode);
                }
            }
        }
        for (name, opacity) in &self.opacity_directives {
            if let Some(i) = self.nodes.find(name) {
                self.nodes.set_opacity(i, *opacity);
            }
        }
    }

    fn poll_loading(&mut self) {
        let Some((path, rx)) = &self.loading else {
            return;
        };
        let result = match rx.try_recv() {
            Ok(r) => r,
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                Err(format!("loading {} stopped unexpectedly", path.display()))
            }
        };
        self.loading = None;
        self.notice = None;
        match result {
            Ok((scene, effects, effects_error)) => {
                self.error = effects_error;
                self.set_scene_with_effects(scene, effects);
            }
            Err(e) => self.error = Some(format!("{e} — still showing {}", self.scene.name)),
        }
    }

    fn take_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        if let Some(file) = dropped.last() {
            self.load(file.path().to_path_buf());
        }
    }

    /// Draws the whole UI into `ui` (the root of a window or of a test harness).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.poll_loading();
        self.take_dropped_files(&ctx);
        if let Some(path) = self.browser.ui(&ctx) {
            self.load(path);
        }
        self.drive_vertex_ao(&ctx);
        crate::ui::panels(self, ui);
        if self.loading.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(30));
        }
        // Temporal accumulation converges over the next frames of a still view.
        if self
            .settings
            .temporal
            .is_some_and(|cap| self.temporal_frames() < u64::from(cap))
        {
            ctx.request_repaint();
        }
        self.drive_auto_run(&ctx);
    }

    /// Renders the view at `size` pixels if anything changed (or always when
    /// continuous); false when there is nothing to show.
    pub(crate) fn render_view(&mut self, size: [u32; 2]) -> bool {
        let settings = self.frame_settings();
        let ao_method = self.drawn_ao_method();
        let clip_planes = self.clip_planes();
        let Some(renderer) = self.renderer.as_mut() else {
            return false;
        };
        let (drawn, ao_only) = self.nodes.effective_cached();
        let (drawn, ao_only) = (drawn.to_vec(), ao_only.to_vec());
        let key = FrameKey {
            scene: self.scene_generation,
            view: self.camera.view(),
            settings,
            drawn,
            ao_only,
            tints: self.nodes.tints(),
            opacity: self.nodes.opacity.clone(),
            clip: self.clip,
            options: self.options.clone(),
            size,
            effects: self.effects.current,
            ao_method,
        };
        // A still view keeps rendering while temporal accumulation converges.
        let converging = settings
            .temporal
            .is_some_and(|cap| renderer.temporal_frames() < u64::from(cap));
        let continuous =
            self.options.continuous || self.auto.is_some() || self.budget.is_some() || converging;
        if !continuous && self.last_key.as_ref() == Some(&key) && self.shown {
            self.last_frame_start = None;
            return true;
        }
        let start = Instant::now();
        let interval = self
            .last_frame_start
            .filter(|_| continuous)
            .map(|t| (start - t).as_secs_f64() * 1e3);
        self.last_frame_start = Some(start);
        let params = FrameParams {
            scene: &self.scene,
            view: key.view,
            settings: &key.settings,
            visible: &key.drawn,
            ao_only: &key.ao_only,
            tints: &key.tints,
            opacity: &key.opacity,
            clip: &clip_planes,
            mode: self.options.mode,
            split: self.options.split,
            mip: self.options.mip,
            prepass_normals: self.options.prepass_normals,
            second_layer: self.options.second_layer,
            depth_range: depth_range(&self.scene, &key.view),
            effects: &self.effects.current,
            ao_method: key.ao_method,
        };
        match renderer.render(&self.device, &self.queue, size[0], size[1], &params) {
            Ok(stats) => {
                self.render_error = None;
                self.timings.push(&stats, interval);
                self.sao_ran = stats.sao_ran;
                if self.layer_ms_mode != self.options.mode {
                    self.layer_ms = [None; 2];
                    self.layer_ms_mode = self.options.mode;
                }
                if stats.sao_ran && !stats.reallocated {
                    self.layer_ms[usize::from(self.options.second_layer)] = Some(stats.wall_ms);
                }
                feed_budget(&mut self.budget, self.render_size, &stats, size);
                if stats.reallocated || !self.shown {
                    let view = renderer.color_view().expect("rendered");
                    crate::blit::ViewBlit::set_view(
                        &mut self.egui_renderer.write(),
                        &self.device,
                        view,
                    );
                    self.shown = true;
                }
                self.render_size = size;
            }
            Err(RenderError::Sao(e @ sao::SaoError::DeviceLost(_))) => {
                self.render_error = Some(format!(
                    "{e}. The last picture stays; restart the viewer to render again."
                ))
            }
            Err(e) => self.render_error = Some(e.to_string()),
        }
        self.last_key = Some(key);
        self.shown
    }

    /// The toolbar's PNG path (what **Save PNG** and **Save screenshot** write).
    pub fn screenshot_path_mut(&mut self) -> &mut String {
        &mut self.screenshot_path
    }

    /// The three clipping planes (axis presets).
    pub fn clip_mut(&mut self) -> &mut [ClipSetting; 3] {
        &mut self.clip
    }

    /// The plane (0..3) the view's Ctrl-drag moves and Ctrl-click orients
    /// (the scene panel's "drag" choice).
    pub fn clip_target(&self) -> usize {
        self.clip_target
    }

    /// Chooses the plane the view's gestures act on (clamped to 0..3).
    pub fn set_clip_target(&mut self, k: usize) {
        self.clip_target = k.min(self.clip.len() - 1);
    }

    /// A Ctrl-drag in the view, the pointer at `pos` (points) in a view of
    /// `size` points; `origin` is where the drag began if this is its first
    /// frame. The target plane, switched on, moves along its normal so that
    /// it follows the pointer ([`crate::drag_distance`] of the whole drag,
    /// from the plane as it was when the drag began).
    pub(crate) fn drag_clip(&mut self, pos: egui::Pos2, origin: egui::Pos2, size: egui::Vec2) {
        let k = self.clip_target;
        let (start, origin) = *self.clip_drag.get_or_insert_with(|| {
            let plane = ClipSetting {
                enabled: true,
                ..self.clip[k]
            };
            (plane, origin)
        });
        let total = pos - origin;
        let Some(plane) = start.plane(&self.scene) else {
            return;
        };
        let distance = crate::clip::drag_distance(
            plane,
            &self.camera.view(),
            glam::DVec2::new(f64::from(size.x), f64::from(size.y)),
            glam::DVec2::new(f64::from(total.x), f64::from(total.y)),
        );
        let mut moved = start;
        moved.move_along_normal(&self.scene, distance);
        self.clip[k] = moved;
    }

    /// Ends a Ctrl-drag of a plane (the next one starts from where it is).
    pub(crate) fn end_clip_drag(&mut self) {
        self.clip_drag = None;
    }

    /// Makes plane `k` (0..3) a free plane facing the camera, its normal the
    /// view direction, through the world point `through` (`None`: the
    /// scene's centre), and switches it on: what lies between the camera and
    /// that point is cut away. An index out of range changes nothing.
    pub fn face_camera(&mut self, k: usize, through: Option<glam::DVec3>) {
        let Some((centre, _)) = crate::clip::scene_centre(&self.scene) else {
            return;
        };
        let forward = self.camera.direction();
        if let Some(c) = self.clip.get_mut(k) {
            c.face(&self.scene, forward, through.unwrap_or(centre));
            c.enabled = true;
        }
    }

    /// Ctrl-click at pixel (`x`, `y`) of the last frame: the target plane
    /// faces the camera through the surface drawn there (the scene's centre
    /// on sky). A readback failure is shown in the status line.
    pub fn face_camera_at(&mut self, x: u32, y: u32) {
        let Some(r) = self.renderer.as_mut() else {
            return;
        };
        let through = match r.probe(&self.device, &self.queue, x, y) {
            Ok(p) => p.nearest().and_then(|h| r.unproject(x, y, h.depth)),
            Err(e) => {
                self.notice = Some(format!("reading the pixel failed: {e}"));
                return;
            }
        };
        self.face_camera(self.clip_target, through);
    }

    /// What lies under pixel (`x`, `y`) of the last rendered frame.
    pub fn probe(&mut self, x: u32, y: u32) -> Result<crate::PixelProbe, String> {
        self.renderer
            .as_mut()
            .ok_or("no renderer")?
            .probe(&self.device, &self.queue, x, y)
    }

    /// The world point drawn at pixel (`x`, `y`) of the last rendered frame
    /// (the nearest surface there), `None` on sky.
    pub fn world_point_at(&mut self, x: u32, y: u32) -> Option<glam::DVec3> {
        let hit = self.probe(x, y).ok()?.nearest()?;
        self.renderer.as_ref()?.unproject(x, y, hit.depth)
    }

    /// The camera (read only).
    pub fn camera(&self) -> &CameraController {
        &self.camera
    }

    /// The enabled clipping planes in world space.
    pub fn clip_planes(&self) -> sao_scene::clip::ClipPlanes {
        let planes: Vec<glam::DVec4> = self
            .clip
            .iter()
            .filter_map(|c| c.plane(&self.scene))
            .collect();
        // At most three planes of unit, finite normals (`ClipSetting::plane`
        // leaves out the others): always valid.
        sao_scene::clip::ClipPlanes::new(&planes).unwrap_or_default()
    }

    /// The offscreen screenshot's options.
    pub fn shot_options_mut(&mut self) -> &mut ShotOptions {
        &mut self.shot
    }

    /// Renders the current view offscreen at `shot.width` pixels wide (the
    /// height from the view's aspect; 0: the view's size), shaded with or
    /// without AO as `shot.with_ao` says, and saves it as PNG; returns the
    /// image's size. The view itself re-renders at its size on the next
    /// frame. A width over the device's texture limit is an error naming it.
    pub fn save_screenshot(
        &mut self,
        path: &std::path::Path,
        shot: ShotOptions,
    ) -> Result<[u32; 2], String> {
        let [vw, vh] = self.render_size;
        if vw == 0 || vh == 0 {
            return Err("nothing rendered yet".into());
        }
        let limit = self.device.limits().max_texture_dimension_2d;
        let (w, h) = if shot.width == 0 {
            (vw, vh)
        } else {
            let h = (f64::from(shot.width) * f64::from(vh) / f64::from(vw)).round() as u32;
            (shot.width, h.max(1))
        };
        if w > limit || h > limit {
            return Err(format!(
                "a {w}x{h} screenshot exceeds the device's {limit} pixel texture limit"
            ));
        }
        let mode = match shot.with_ao {
            Some(true) => ViewMode::WithAo,
            Some(false) => ViewMode::WithoutAo,
            None => self.options.mode,
        };
        let settings = self.frame_settings();
        let ao_method = self.drawn_ao_method();
        let (drawn, ao_only) = self.nodes.effective_cached();
        let (drawn, ao_only) = (drawn.to_vec(), ao_only.to_vec());
        let tints = self.nodes.tints();
        let opacity = self.nodes.opacity.clone();
        let clip_planes = self.clip_planes();
        let view = self.camera.view();
        let depth = depth_range(&self.scene, &view);
        let renderer = self.renderer.as_mut().ok_or("no renderer")?;
        let params = FrameParams {
            scene: &self.scene,
            view,
            settings: &settings,
            visible: &drawn,
            ao_only: &ao_only,
            tints: &tints,
            opacity: &opacity,
            clip: &clip_planes,
            mode,
            split: self.options.split,
            mip: self.options.mip,
            prepass_normals: self.options.prepass_normals,
            second_layer: self.options.second_layer,
            depth_range: depth,
            effects: &self.effects.current,
            ao_method,
        };
        renderer
            .render(&self.device, &self.queue, w, h, &params)
            .map_err(|e| e.to_string())?;
        let img = renderer.read_color(&self.device, &self.queue)?;
        // The view's targets are reallocated (and shown again) next frame.
        self.last_key = None;
        crate::screenshot::save_png(&img, path)?;
        Ok([w, h])
    }

    /// The last rendered frame (the render alone, at its size in pixels).
    pub fn view_image(&self) -> Result<image::RgbaImage, String> {
        let r = self.renderer.as_ref().ok_or("no renderer")?;
        r.read_color(&self.device, &self.queue)
    }

    /// What the effects view's render graph drew in the last effects-view
    /// frame, before the nodes' colours and the see-through nodes were
    /// composited over it (the render's size in pixels).
    pub fn effects_picture(&self) -> Result<image::RgbaImage, String> {
        let r = self.renderer.as_ref().ok_or("no renderer")?;
        r.read_effects_picture(&self.device, &self.queue)
    }

    /// Saves the current view (the render alone) as PNG.
    pub fn save_view_png(&self, path: &std::path::Path) -> Result<(), String> {
        let r = self.renderer.as_ref().ok_or("no renderer")?;
        let img = r.read_color(&self.device, &self.queue)?;
        crate::screenshot::save_png(&img, path)
    }

    fn drive_auto_run(&mut self, ctx: &egui::Context) {
        let Some(mut auto) = self.auto.take() else {
            return;
        };
        self.step_auto_run(ctx, &mut auto);
        self.auto = Some(auto);
    }

    fn step_auto_run(&mut self, ctx: &egui::Context, auto: &mut AutoRun) {
        ctx.request_repaint();
        if self.loading.is_some() || self.vertex_ao_pending() {
            return;
        }
        if auto.counted < auto.frames + 1 {
            auto.counted += 1;
            return;
        }
        if !auto.requested {
            auto.requested = true;
            let n = auto.frames as usize;
            println!("adapter: {}", self.adapter);
            println!(
                "scene: {} ({} triangles), view {}x{} px, window {:.0}x{:.0} points",
                self.scene.name,
                self.scene.triangle_count(),
                self.render_size[0],
                self.render_size[1],
                ctx.content_rect().width(),
                ctx.content_rect().height(),
            );
            println!(
                "median over {n} frames: frame interval {:.1} ms, render (submit to GPU done) {:.1} ms",
                self.timings.median_interval_ms(n).unwrap_or(f64::NAN),
                self.timings.median_render_ms(n).unwrap_or(f64::NAN),
            );
            match self.vertex_ao_status() {
                VertexAoStatus::Ready(ao) if self.ao_method.needs_vertex_ao() => println!(
                    "AO method: {}; vertex AO: {} vertices, {} pass(es), computed in {:.2} s",
                    self.ao_method.describe(),
                    ao.vertices,
                    ao.passes,
                    ao.elapsed.as_secs_f64()
                ),
                VertexAoStatus::Failed(e) => println!("vertex AO failed: {e}"),
                _ => println!("AO method: {}", self.drawn_ao_method().describe()),
            }
            match (auto.path.clone(), auto.window) {
                (Some(path), true) => {
                    let done = auto.done.clone();
                    ctx.request_screenshot(move |img| {
                        match crate::screenshot::save_png(
                            &crate::screenshot::from_color_image(&img),
                            &path,
                        ) {
                            Ok(()) => println!("wrote {}", path.display()),
                            Err(e) => eprintln!("{e}"),
                        }
                        done.store(true, Ordering::SeqCst);
                    });
                }
                (Some(path), false) => {
                    let saved = match self.shot.width {
                        0 => self.save_view_png(&path),
                        _ => self.save_screenshot(&path, self.shot).map(|_| ()),
                    };
                    match saved {
                        Ok(()) => println!("wrote {}", path.display()),
                        Err(e) => eprintln!("{e}"),
                    }
                    auto.done.store(true, Ordering::SeqCst);
                }
                (None, _) => auto.done.store(true, Ordering::SeqCst),
            }
        }
        if auto.done.load(Ordering::SeqCst) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// Near and far distances of the scene's bounds from the eye, for the depth views.
fn depth_range(scene: &Scene, view: &View) -> (f32, f32) {
    let Some((lo, hi)) = scene.bounds() else {
        return (view.near as f32, 100.0);
    };
    let centre = scene.origin + 0.5 * (lo + hi).as_dvec3();
    let radius = 0.5 * f64::from((hi - lo).length());
    let d = (centre - view.eye).length();
    let near = (d - radius).max(view.near);
    ((near) as f32, (d + radius).max(near * 1.01) as f32)
}

/// Feeds a frame's cost to budget mode: the node's timestamps where they
/// account for at least a quarter of the frame's wall time, otherwise
/// (lavapipe's timestamps read near zero) the whole render's wall time. A
/// new size restarts its predictions instead.
fn feed_budget(
    budget: &mut Option<sao::SaoBudget>,
    last_size: [u32; 2],
    stats: &crate::render::FrameStats,
    size: [u32; 2],
) {
    let Some(b) = budget else { return };
    if size != last_size {
        b.resize(size[0], size[1]);
        return;
    }
    if !stats.sao_ran {
        return;
    }
    match stats
        .passes
        .as_ref()
        .filter(|t| t.total_ms() >= 0.25 * stats.wall_ms)
    {
        Some(t) => b.observe(t),
        None => b.observe_total_ms(stats.wall_ms),
    };
}

#[cfg(test)]
mod second_layer_tests {
    use super::*;

    #[test]
    fn the_second_layer_starts_on_except_for_large_scenes_on_a_cpu() {
        assert!(second_layer_by_default(false, 10_000_000));
        assert!(second_layer_by_default(
            true,
            CPU_SECOND_LAYER_MAX_TRIANGLES
        ));
        assert!(!second_layer_by_default(
            true,
            CPU_SECOND_LAYER_MAX_TRIANGLES + 1
        ));
    }
}
