//! egui_kittest UI tests on the real wgpu path (lavapipe on CI): the viewer
//! starts and draws the courtyard; the window shows the render's pixels
//! unchanged; switching to AO-only changes the picture;
//! hiding an organ of the medical scene changes it; a bad file shows an error
//! and keeps the scene; vertex AO (computed in the background) changes the
//! AO-only picture and "both" is darker than either alone. Pictures are compared with each other (mean absolute
//! difference inside the view), never with committed goldens, because
//! software rasterizers differ across CPUs.

use eframe::{egui, egui_wgpu};
use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, wgpu::WgpuTestRenderer};
use sao_viewer::{
    AoMethod, Cli, NodeMode, UnknownAoMethod, VertexAoStatus, ViewerApp, mean_abs_diff,
};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A device made the way the app makes it (the node's limits), on kittest's
/// adapter choice (software rasterizers first).
fn render_state() -> egui_wgpu::RenderState {
    let setup = sao_viewer::wgpu_setup(egui_kittest::wgpu::default_wgpu_setup());
    let instance = pollster::block_on(setup.new_instance());
    let config = egui_wgpu::WgpuConfiguration {
        wgpu_setup: setup,
        ..Default::default()
    };
    pollster::block_on(egui_wgpu::RenderState::create(
        &config,
        &instance,
        None,
        egui_wgpu::RendererOptions::PREDICTABLE,
    ))
    .unwrap_or_else(|e| panic!("{} ({e})", sao_viewer::NO_ADAPTER_HELP))
}

fn harness(scene: Option<PathBuf>) -> Harness<'static, ViewerApp> {
    let rs = render_state();
    let app = ViewerApp::new(&rs, scene);
    let mut h = Harness::builder()
        .with_size(egui::vec2(900.0, 560.0))
        .renderer(WgpuTestRenderer::from_render_state(rs))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    wait_loaded(&mut h);
    h
}

fn wait_loaded(h: &mut Harness<'static, ViewerApp>) {
    // A click that starts a load is only handled by a later frame: step until
    // the load is in flight (or a few frames went by with none), then wait for
    // it. Checking `is_loading` before the click is processed raced with the
    // loader thread on a busy machine.
    for _ in 0..5 {
        h.step();
        if h.state().is_loading() {
            break;
        }
    }
    let start = Instant::now();
    while h.state().is_loading() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "scene load timed out"
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run();
}

/// The rendered window and the view's rectangle in pixels (inset by 2 px).
fn view_picture(h: &mut Harness<'static, ViewerApp>) -> (image::RgbaImage, egui::Rect) {
    h.remove_cursor();
    h.run();
    let img = h.render().expect("kittest render");
    let ppp = h.ctx.pixels_per_point();
    let rect = h.state().view_rect().expect("the view was drawn");
    let px = egui::Rect::from_min_max(
        (rect.min.to_vec2() * ppp).to_pos2(),
        (rect.max.to_vec2() * ppp).to_pos2(),
    );
    (img, px.shrink(2.0))
}

fn scenes_dir() -> PathBuf {
    let dir = std::env::var_os("SAO_SCENES").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes"),
        PathBuf::from,
    );
    assert!(
        dir.join("SOURCES.md").is_file(),
        "shared scenes not found at {} (set SAO_SCENES to the folder holding medical/ and classic/)",
        dir.display()
    );
    dir
}

/// Fraction of the view's pixels whose RGB differs by more than 8 in some channel.
fn changed_fraction(a: &image::RgbaImage, b: &image::RgbaImage, r: egui::Rect) -> f64 {
    let (mut n, mut changed) = (0u64, 0u64);
    for y in r.min.y as u32..r.max.y as u32 {
        for x in r.min.x as u32..r.max.x as u32 {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            n += 1;
            changed += u64::from((0..3).any(|c| p[c].abs_diff(q[c]) > 8));
        }
    }
    changed as f64 / n as f64
}

#[test]
fn starts_and_draws_the_courtyard() {
    let mut h = harness(None);
    assert_eq!(h.state().scene().name, "courtyard");
    assert!(h.state().frames_rendered() >= 1);
    let (a, rect) = view_picture(&mut h);
    assert!(
        rect.width() > 100.0 && rect.height() > 100.0,
        "view too small: {rect:?}"
    );
    // A drawn scene is not one flat colour: the luminance varies.
    let lum: Vec<f64> = (rect.min.y as u32..rect.max.y as u32)
        .flat_map(|y| (rect.min.x as u32..rect.max.x as u32).map(move |x| (x, y)))
        .map(|(x, y)| {
            let p = a.get_pixel(x, y);
            (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0
        })
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let sd = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64).sqrt();
    eprintln!("courtyard view: luminance sd {sd:.2}");
    assert!(sd > 10.0, "the view looks flat (luminance sd {sd:.2})");
    // Same state twice: the same picture (the baseline the other tests' thresholds stand on).
    let (b, _) = view_picture(&mut h);
    let same = mean_abs_diff(&a, &b, rect).unwrap();
    assert!(same < 0.5, "an unchanged view changed by {same:.3}");
    // Resizing reallocates targets but never rebuilds the SAO node.
    h.set_size(egui::vec2(700.0, 500.0));
    h.run();
    assert_eq!(h.state().node_builds(), 1);
}

#[test]
fn the_window_shows_the_render_unchanged() {
    // The offscreen image holds gamma-encoded RGBA8; egui must show those
    // values as they are (an sRGB view decoded them a second time once,
    // darkening the window by about 50 levels while saved PNGs looked right).
    let mut h = harness(None);
    h.state_mut().options_mut().render_scale = 1.0; // one texel per pixel
    let (window, rect) = view_picture(&mut h);
    let path = std::env::temp_dir().join(format!("sao-viewer-render-{}.png", std::process::id()));
    h.state().save_view_png(&path).expect("save the render");
    let render = image::open(&path).expect("read the render back").to_rgba8();
    std::fs::remove_file(&path).ok();
    let ppp = h.ctx.pixels_per_point();
    let origin = (h.state().view_rect().unwrap().min.to_vec2() * ppp).round();
    let (mut sum, mut n) = (0.0f64, 0u64);
    for y in rect.min.y as u32..rect.max.y as u32 {
        for x in rect.min.x as u32..rect.max.x as u32 {
            let (rx, ry) = (x - origin.x as u32, y - origin.y as u32);
            if rx >= render.width() || ry >= render.height() {
                continue;
            }
            let (p, q) = (window.get_pixel(x, y), render.get_pixel(rx, ry));
            sum += (0..3).map(|c| f64::from(p[c].abs_diff(q[c]))).sum::<f64>() / 3.0;
            n += 1;
        }
    }
    assert!(n > 10_000, "too few compared pixels: {n}");
    let mean = sum / n as f64;
    eprintln!("window vs render: mean |difference| {mean:.3} over {n} px");
    assert!(
        mean < 2.0,
        "the window differs from the render by {mean:.2} levels"
    );
}

#[test]
fn switching_to_ao_only_changes_the_picture() {
    let mut h = harness(None);
    let (a, rect) = view_picture(&mut h);
    h.get_by_label("AO only").click();
    let (b, rect_b) = view_picture(&mut h);
    assert_eq!(rect, rect_b);
    let d = mean_abs_diff(&a, &b, rect).unwrap();
    eprintln!("AO-only vs shaded: mean abs diff {d:.2}");
    assert!(
        d > 5.0,
        "AO-only view differs from the shaded one by only {d:.3}"
    );
    // AO only is grey wherever there is geometry.
    let grey = (rect.min.y as u32..rect.max.y as u32)
        .flat_map(|y| (rect.min.x as u32..rect.max.x as u32).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let p = b.get_pixel(x, y);
            p[0].abs_diff(p[1]) <= 2 && p[1].abs_diff(p[2]) <= 2
        })
        .count() as f64
        / f64::from((rect.width() * rect.height()) as u32);
    eprintln!("AO-only view: {grey:.2} grey");
    assert!(grey > 0.3, "only {grey:.2} of the AO-only view is grey");
}

#[test]
fn hiding_an_organ_changes_the_picture() {
    let path = scenes_dir().join("medical/hra_vh_male_organs.glb");
    let mut h = harness(Some(path));
    assert_eq!(h.state().error(), None);
    assert_eq!(h.state().scene().name, "hra_vh_male_organs");
    let (a, rect) = view_picture(&mut h);
    h.get_by_label("VH_M_liver").click();
    let (b, _) = view_picture(&mut h);
    let hidden = changed_fraction(&a, &b, rect);
    eprintln!("liver hidden: {hidden:.4} of the view changed");
    assert!(
        hidden > 0.005,
        "hiding the liver changed only {hidden:.4} of the view"
    );
    // Showing it again restores the picture.
    h.get_by_label("VH_M_liver").click();
    let (c, _) = view_picture(&mut h);
    let back = mean_abs_diff(&a, &c, rect).unwrap();
    assert!(
        back < 0.5,
        "re-showing the liver left a difference of {back:.3}"
    );
    // Drawing it as AO only changes it too, in the shaded view.
    let liver = h
        .state()
        .scene()
        .objects
        .iter()
        .position(|o| o.name == "VH_M_liver")
        .unwrap();
    h.state_mut()
        .nodes_mut()
        .set_mode_recursive(liver, NodeMode::AoOnly);
    let (d, _) = view_picture(&mut h);
    let ao = changed_fraction(&a, &d, rect);
    eprintln!("liver AO only: {ao:.4} of the view changed");
    assert!(ao > 0.005, "AO-only liver changed only {ao:.4} of the view");
}

#[test]
fn a_bad_file_shows_an_error_and_keeps_the_scene() {
    let mut h = harness(None);
    let (a, rect) = view_picture(&mut h);
    let bad = std::env::temp_dir().join(format!("sao_viewer_bad_{}.glb", std::process::id()));
    std::fs::write(&bad, b"glTF but not really").unwrap();
    for path in [PathBuf::from("/nonexistent/no_such_scene.glb"), bad.clone()] {
        h.get_by_label("Open…").click();
        h.run();
        *h.state_mut().browser_path_mut() = path.display().to_string();
        h.get_by_label("Open file").click();
        wait_loaded(&mut h);
        let err = h.state().error().unwrap_or_default().to_string();
        assert!(
            err.contains("cannot load"),
            "no load error for {}: {err:?}",
            path.display()
        );
        assert!(
            h.query_by_label_contains("cannot load").is_some(),
            "the error is not shown in the window"
        );
        assert_eq!(h.state().scene().name, "courtyard");
        h.get_by_label("Dismiss").click();
        let (b, rect_b) = view_picture(&mut h);
        assert_eq!(rect, rect_b);
        let d = mean_abs_diff(&a, &b, rect).unwrap();
        assert!(d < 0.5, "the view changed by {d:.3} after a failed load");
    }
    let _ = std::fs::remove_file(bad);
}

/// A file dropped on the window, as the windowing integration would hand it over.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn dropping_a_gltf_loads_it() {
    let mut h = harness(None);
    let (a, rect) = view_picture(&mut h);
    let path = scenes_dir().join("medical/VH_M_Thymus.glb");
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(path)));
    h.step();
    wait_loaded(&mut h);
    assert_eq!(h.state().error(), None);
    assert_eq!(h.state().scene().name, "VH_M_Thymus");
    let (b, _) = view_picture(&mut h);
    let d = mean_abs_diff(&a, &b, rect).unwrap();
    eprintln!("thymus vs courtyard: mean abs diff {d:.2}");
    assert!(d > 5.0, "the dropped scene looks like the old one ({d:.3})");
}

#[test]
fn the_scene_effects_view_runs_only_what_the_effects_need() {
    let mut h = harness(None);
    // The courtyard declares AO with bent normals and the sky, in code.
    let declared = h.state().effects().declared;
    assert!(declared.ao.is_some_and(|a| a.bent_normals) && declared.environment.is_some());
    let (plain, rect) = view_picture(&mut h);
    h.get_by_label("Scene effects (render graph)").click();
    let (lit, _) = view_picture(&mut h);
    let d = mean_abs_diff(&plain, &lit, rect).unwrap();
    eprintln!("environment-lit vs shaded with AO: mean abs diff {d:.2}");
    assert!(
        d > 2.0,
        "the effects view looks like the plain one ({d:.3})"
    );
    let frame = h
        .state()
        .last_graph_frame()
        .expect("rendered through the graph")
        .clone();
    let nodes: Vec<_> = frame.passes.iter().map(|p| p.node).collect();
    assert!(
        nodes.contains(&"sao") && nodes.contains(&"environment lighting"),
        "{nodes:?}"
    );
    assert!(frame.culled.contains(&"shading"), "{:?}", frame.culled);

    // AO off (the panel's checkbox): no SAO pass is recorded, the picture changes.
    h.get_by_label("AO (SAO)").click();
    let (no_ao, _) = view_picture(&mut h);
    assert!(h.state().effects().current.ao.is_none());
    let frame = h.state().last_graph_frame().expect("rendered").clone();
    assert!(
        frame.passes.iter().all(|p| p.node != "sao"),
        "{:?}",
        frame.passes
    );
    assert!(frame.culled.contains(&"sao"));
    let d = mean_abs_diff(&lit, &no_ao, rect).unwrap();
    eprintln!("without AO vs with: mean abs diff {d:.2}");
    assert!(d > 0.5, "turning AO off changed nothing ({d:.3})");
}

#[test]
fn budget_mode_picks_settings_live_and_refuses_bad_budgets() {
    let mut h = harness(None);
    // Off by default; the checkbox turns it on with the field's budget.
    assert!(h.state().budget_rung().is_none());
    h.get_by_label("time budget").click();
    h.run();
    assert!(
        h.state().budget_rung().is_some(),
        "the checkbox turns it on"
    );
    // A budget nothing can meet ends on the cheapest rung; the panel says so.
    h.state_mut().set_budget(Some(0.01)).unwrap();
    for _ in 0..8 {
        h.step();
    }
    h.run();
    assert_eq!(h.state().budget_rung(), Some(sao::LADDER[0]));
    let cheapest = sao::LADDER[0];
    let label = format!(
        "budget picks: {:?} resolution, s = {}",
        cheapest.resolution, cheapest.samples
    );
    assert!(h.query_by_label_contains(&label).is_some(), "{label}");
    // Bad budgets are refused with the node's error and change nothing.
    for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
        let e = h.state_mut().set_budget(Some(bad)).unwrap_err();
        assert!(e.contains("budget_ms"), "{e}");
        assert_eq!(h.state().budget_rung(), Some(sao::LADDER[0]));
    }
    // A budget far above the view's cost ends on the most accurate rung.
    h.state_mut().set_budget(Some(1.0e4)).unwrap();
    for _ in 0..8 {
        h.step();
    }
    assert_eq!(
        h.state().budget_rung(),
        Some(sao::LADDER[sao::LADDER.len() - 1])
    );
    h.state_mut().set_budget(None).unwrap();
    assert!(h.state().budget_rung().is_none());
}

/// Steps until the chosen vertex-AO method is drawn (its vertex AO computed
/// in the background and attached); fails on a computation error.
fn wait_vertex_ao(h: &mut Harness<'static, ViewerApp>) {
    let start = Instant::now();
    loop {
        h.step();
        match h.state().vertex_ao_status() {
            VertexAoStatus::Ready(_) if h.state().drawn_ao_method() == h.state().ao_method() => {
                break;
            }
            VertexAoStatus::Failed(e) => panic!("vertex AO failed: {e}"),
            _ => {}
        }
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "vertex AO timed out"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    h.run();
}

/// Mean luminance (0..=255, gamma-encoded) over the view.
fn mean_luminance(img: &image::RgbaImage, r: egui::Rect) -> f64 {
    let (mut sum, mut n) = (0.0, 0u64);
    for y in r.min.y as u32..r.max.y as u32 {
        for x in r.min.x as u32..r.max.x as u32 {
            let p = img.get_pixel(x, y);
            sum += (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0;
            n += 1;
        }
    }
    sum / n as f64
}

#[test]
fn vertex_ao_changes_the_ao_only_picture_and_both_is_darkest() {
    let mut h = harness(None);
    assert_eq!(h.state().ao_method(), AoMethod::Sao);
    h.get_by_label("AO only").click();
    let (sao, rect) = view_picture(&mut h);
    assert!(h.state().sao_ran_last_frame());
    assert!(
        !h.state().vertex_ao_target_allocated(),
        "the vertex-AO target exists before vertex AO was used"
    );
    h.get_by_label("Vertex AO").click();
    h.step();
    h.step();
    // Computing in the background, SAO still drawn meanwhile (a small scene
    // may already be done).
    if let VertexAoStatus::Computing { .. } = h.state().vertex_ao_status() {
        assert_eq!(h.state().drawn_ao_method(), AoMethod::Sao);
        assert!(h.query_by_label_contains("computing vertex AO").is_some());
    }
    wait_vertex_ao(&mut h);
    assert!(h.state().vertex_ao_target_allocated());
    let (vertex, rect_v) = view_picture(&mut h);
    assert_eq!(rect, rect_v, "the panel's status text moved the view");
    let d = mean_abs_diff(&sao, &vertex, rect).unwrap();
    eprintln!("AO only, vertex AO vs SAO: mean abs diff {d:.2}");
    assert!(d > 2.0, "vertex AO looks like SAO ({d:.3})");
    // Vertex AO alone does not need the node: it is not run.
    assert!(
        !h.state().sao_ran_last_frame(),
        "SAO ran under vertex AO alone"
    );

    h.get_by_label("Both").click();
    let (both, rect_b) = view_picture(&mut h);
    assert_eq!(rect, rect_b);
    assert!(
        h.state().sao_ran_last_frame(),
        "SAO did not run for \"both\""
    );
    let [ls, lv, lb] = [&sao, &vertex, &both].map(|i| mean_luminance(i, rect));
    eprintln!("AO only, mean luminance: SAO {ls:.2}, vertex {lv:.2}, both {lb:.2}");
    // The product of two visibilities in [0, 1] is at most either; allow
    // for 8-bit rounding.
    assert!(
        lb <= ls + 0.5 && lb <= lv + 0.5,
        "both is lighter than one alone"
    );
    assert!(lb < ls - 0.5 || lb < lv - 0.5, "both darkens nothing");

    // Back to SAO: the SAO picture again, nothing recomputed.
    h.get_by_label("SAO").click();
    let (again, _) = view_picture(&mut h);
    let same = mean_abs_diff(&sao, &again, rect).unwrap();
    assert!(
        same < 0.5,
        "SAO changed by {same:.3} after a vertex-AO round trip"
    );
    assert!(matches!(
        h.state().vertex_ao_status(),
        VertexAoStatus::Ready(_)
    ));

    // A new scene starts with SAO again.
    h.get_by_label("Vertex AO").click();
    h.run();
    h.state_mut()
        .set_scene(sao_scene::procedural::box_on_plane());
    h.run();
    assert_eq!(h.state().ao_method(), AoMethod::Sao);
    assert_eq!(h.state().drawn_ao_method(), AoMethod::Sao);
}

#[test]
fn a_bad_mesh_reports_a_vertex_ao_error_in_the_window() {
    let mut h = harness(None);
    let mut scene = sao_scene::procedural::box_on_plane();
    scene.objects[1].positions[0] = glam::Vec3::NAN;
    h.state_mut().set_scene(scene);
    h.run();
    h.get_by_label("Vertex AO").click();
    let start = Instant::now();
    let message = loop {
        h.step();
        if let VertexAoStatus::Failed(e) = h.state().vertex_ao_status() {
            break e;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no error came");
        std::thread::sleep(Duration::from_millis(20));
    };
    h.run();
    eprintln!("vertex AO error: {message}");
    assert!(message.contains("non-finite position"), "{message}");
    assert!(
        h.query_by_label_contains("vertex AO failed").is_some(),
        "the error is not shown in the window"
    );
    assert_eq!(h.state().drawn_ao_method(), AoMethod::Sao);
}

#[test]
fn an_unknown_ao_method_is_a_typed_error() {
    use clap::Parser;
    let parse = |v: &str| Cli::try_parse_from(["sao-viewer", "--ao-method", v]).unwrap();
    assert_eq!(
        parse("ssao").ao_method(),
        Err(UnknownAoMethod("ssao".into()))
    );
    assert_eq!(
        Cli::try_parse_from(["sao-viewer"]).unwrap().ao_method(),
        Ok(AoMethod::Sao)
    );
    for (name, method) in [
        ("sao", AoMethod::Sao),
        ("vertex", AoMethod::Vertex),
        ("both", AoMethod::Both),
    ] {
        assert_eq!(parse(name).ao_method(), Ok(method));
    }
    let mut h = harness(None);
    let e = h.state_mut().apply_cli(&parse("Vertex")).unwrap_err();
    assert!(e.contains("--ao-method `Vertex`"), "{e}");
    // A valid one is what every scene starts with.
    h.state_mut().apply_cli(&parse("both")).unwrap();
    assert_eq!(h.state().ao_method(), AoMethod::Both);
    h.state_mut()
        .set_scene(sao_scene::procedural::box_on_plane());
    assert_eq!(h.state().ao_method(), AoMethod::Both);
}

#[test]
fn a_lost_device_is_shown_not_a_crash() {
    let rs = render_state();
    let device = rs.device.clone();
    let app = ViewerApp::new(&rs, None);
    let mut h = Harness::builder()
        .with_size(egui::vec2(900.0, 560.0))
        .renderer(WgpuTestRenderer::from_render_state(rs))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    wait_loaded(&mut h);
    assert!(h.state().frames_rendered() > 0);
    device.destroy();
    let _ = device.poll(wgpu::PollType::wait_indefinitely());
    // A settings change asks for a new frame, which meets the lost device.
    h.state_mut().settings_mut().radius *= 1.25;
    for _ in 0..3 {
        h.step();
    }
    assert!(
        h.query_by_label_contains("device was lost").is_some(),
        "the loss is not shown in the window"
    );
}

#[test]
fn temporal_accumulation_converges_on_a_still_camera() {
    let mut h = harness(None);
    h.state_mut().settings_mut().samples = 3;
    let (one, rect) = view_picture(&mut h);
    h.state_mut().settings_mut().temporal = Some(32);
    h.step();
    let first = h.state().temporal_frames();
    // The viewer keeps rendering the still view until the cap is reached.
    for _ in 0..60 {
        h.step();
        if h.state().temporal_frames() >= 32 {
            break;
        }
    }
    let later = h.state().temporal_frames();
    assert!(
        first >= 1 && later >= 32,
        "frames {first} -> {later}: not accumulating"
    );
    assert!(
        h.query_by_label_contains("temporal:").is_some(),
        "the frame count is not in the status line"
    );
    // The converged picture differs from one frame of 3 taps (less noise).
    let (converged, _) = view_picture(&mut h);
    let d = mean_abs_diff(&one, &converged, rect).unwrap();
    assert!(d > 0.05, "accumulating changed the picture by only {d:.3}");
}
