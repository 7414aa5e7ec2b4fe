//! egui_kittest UI tests on the real wgpu path (lavapipe on CI): the viewer
//! starts and draws the courtyard; the window shows the render's pixels
//! unchanged; switching to AO-only changes the picture;
//! hiding an organ of the medical scene changes it; a bad file shows an error
//! and keeps the scene; vertex AO (computed in the background) changes the
//! AO-only picture and "both" is darker than either alone. Pictures are compared with each other (mean absolute
//! difference inside the view), never with committed goldens, because
//! software rasterizers differ across CPUs.

use eframe::{egui, egui_wgpu};
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::{Harness, wgpu::WgpuTestRenderer};
use sao_viewer::{AoMethod, Cli, NodeMode, VertexAoStatus, ViewMode, ViewerApp, mean_abs_diff};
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
    // GPU timings reach the UI a frame or two after their frame (reading
    // them never waits), so a change that shows timings (the budget panel)
    // takes a few more frames to settle than egui's default 4.
    let mut h = Harness::builder()
        .with_max_steps(8)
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
    // The list scrolls to the picked row (an animation of some frames).
    for _ in 0..40 {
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
    // Select it in the list, then hide the selection.
    // (Its row lies at the list's bottom edge: scrolled into view first.)
    h.get_by_label("VH_M_liver").scroll_to_me();
    h.run();
    h.get_by_label("VH_M_liver").click();
    h.run();
    assert_eq!(
        h.state().nodes().selection().len(),
        1,
        "the click selected it"
    );
    h.get_by_label("Hide").click();
    let (b, _) = view_picture(&mut h);
    let hidden = changed_fraction(&a, &b, rect);
    eprintln!("liver hidden: {hidden:.4} of the view changed");
    assert!(
        hidden > 0.005,
        "hiding the liver changed only {hidden:.4} of the view"
    );
    // Showing it again restores the picture.
    h.get_by_label("Show all").click();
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
            err.contains(&path.display().to_string()) && err.contains("still showing courtyard"),
            "no load error for {}: {err:?}",
            path.display()
        );
        assert!(
            h.query_by_label_contains("still showing courtyard")
                .is_some(),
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
    // The budget keeps repainting while it moves between rungs (each move
    // waits for GPU timings, a frame or two late): step, do not wait to settle.
    h.run_steps(4);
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
fn unknown_or_bad_command_line_values_are_typed_errors() {
    use clap::Parser;
    let parse = |args: &[&str]| {
        let mut all = vec!["sao-viewer"];
        all.extend_from_slice(args);
        Cli::try_parse_from(all)
    };
    // Opacity and clipping planes: parsed into their values or refused.
    let ok = parse(&[
        "--opacity",
        "VH_M_colon=0.3",
        "--clip",
        "z:0.5:flip",
        "--clip",
        "X:0",
    ])
    .unwrap();
    assert_eq!(ok.opacities, vec![("VH_M_colon".to_string(), 0.3)]);
    assert_eq!(ok.clips.len(), 2);
    assert!(
        ok.clips[0].flip && ok.clips[0].axis == sao_viewer::ClipAxis::Z && ok.clips[0].at == 0.5
    );
    for bad in [
        ["--opacity", "liver"],
        ["--opacity", "liver=2"],
        ["--clip", "w:0.5"],
        ["--clip", "z:1.5"],
        ["--clip", "z:0.5:up"],
        ["--clip", "z"],
    ] {
        assert!(parse(&bad).is_err(), "{bad:?} was accepted");
    }
    // Values clap knows: an unknown one is clap's InvalidValue, naming the
    // valid ones; nothing reaches the viewer.
    for (flag, bad, valid) in [
        ("--ao-method", "ssao", "vertex"),
        ("--ao-method", "Vertex", "both"),
        ("--view", "wireframe", "split"),
        ("--resolution", "eighth", "quarter"),
        ("--second-layer", "maybe", "auto"),
        ("--capture", "desktop", "view"),
    ] {
        // `--flag=value`: a bare "-3" would read as an unknown flag.
        let e = parse(&[&format!("{flag}={bad}")])
            .err()
            .unwrap_or_else(|| panic!("{flag} {bad} parsed"));
        assert_eq!(
            e.kind(),
            clap::error::ErrorKind::InvalidValue,
            "{flag} {bad}"
        );
        assert!(e.to_string().contains(valid), "{e}");
    }
    for (flag, bad) in [
        ("--width", "0"),
        ("--height", "-3"),
        ("--width", "NaN"),
        ("--height", "1e9"),
    ] {
        // `--flag=value`: a bare "-3" would read as an unknown flag.
        let e = parse(&[&format!("{flag}={bad}")])
            .err()
            .unwrap_or_else(|| panic!("{flag} {bad} parsed"));
        assert_eq!(
            e.kind(),
            clap::error::ErrorKind::ValueValidation,
            "{flag} {bad}"
        );
    }
    assert_eq!(parse(&[]).unwrap().ao_method, AoMethod::Sao);
    for (name, method) in [
        ("sao", AoMethod::Sao),
        ("vertex", AoMethod::Vertex),
        ("both", AoMethod::Both),
    ] {
        assert_eq!(parse(&["--ao-method", name]).unwrap().ao_method, method);
    }
    assert_eq!(
        parse(&["--view", "depth"]).unwrap().view,
        ViewMode::LinearDepth
    );
    assert_eq!(
        parse(&["--view", "effects"]).unwrap().view,
        ViewMode::SceneEffects
    );
    // A valid one is what every scene starts with.
    let mut h = harness(None);
    h.state_mut()
        .apply_cli(&parse(&["--ao-method", "both"]).unwrap())
        .unwrap();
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
    // GPU timings reach the UI a frame or two after their frame (reading
    // them never waits), so a change that shows timings (the budget panel)
    // takes a few more frames to settle than egui's default 4.
    let mut h = Harness::builder()
        .with_max_steps(8)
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

/// Pixels of `r` where `a` and `b` differ (more than 8 in a channel).
fn changed_pixels(a: &image::RgbaImage, b: &image::RgbaImage, r: egui::Rect) -> Vec<(u32, u32)> {
    (r.min.y as u32..r.max.y as u32)
        .flat_map(|y| (r.min.x as u32..r.max.x as u32).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            (0..3).any(|c| p[c].abs_diff(q[c]) > 8)
        })
        .collect()
}

/// Mean RGB of `img` over `pixels`.
fn mean_rgb(img: &image::RgbaImage, pixels: &[(u32, u32)]) -> [f64; 3] {
    let mut s = [0.0; 3];
    for &(x, y) in pixels {
        let p = img.get_pixel(x, y);
        for c in 0..3 {
            s[c] += f64::from(p[c]);
        }
    }
    s.map(|v| v / pixels.len().max(1) as f64)
}

#[test]
fn organs_show_their_own_colours_and_a_colour_edit_shows() {
    let path = scenes_dir().join("medical/hra_vh_male_organs.glb");
    let mut h = harness(Some(path));
    assert_eq!(h.state().error(), None);
    let liver = h.state_mut().nodes_mut().find("VH_M_liver").expect("liver");
    let (a, rect) = view_picture(&mut h);
    // The liver's pixels: those that change when it is hidden.
    h.state_mut().nodes_mut().visible[liver] = false;
    let (hidden, _) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[liver] = true;
    let mask = changed_pixels(&a, &hidden, rect);
    assert!(mask.len() > 500, "the liver covers {} px", mask.len());
    // Its own material is a dark red (linear 0.075, 0.021, 0.018): red
    // dominates (a grey albedo gives equal channels, within the sky light's tint).
    let own = mean_rgb(&a, &mask);
    eprintln!("liver's own colour in the view: {own:?}");
    assert!(own[0] > own[1] + 15.0 && own[0] > own[2] + 15.0, "{own:?}");
    // Edited to green: green dominates there.
    h.state_mut().nodes_mut().set_color(liver, [0.1, 0.8, 0.1]);
    let (green, _) = view_picture(&mut h);
    let edited = mean_rgb(&green, &mask);
    eprintln!("liver edited to green: {edited:?}");
    assert!(
        edited[1] > edited[0] + 40.0 && edited[1] > edited[2] + 40.0,
        "{edited:?}"
    );
    // Resetting the colours restores the picture.
    h.get_by_label("Reset colours").click();
    let (back, _) = view_picture(&mut h);
    let d = mean_abs_diff(&a, &back, rect).unwrap();
    assert!(d < 0.5, "reset left a difference of {d:.3}");
}

/// Clicks the view at window pixel (`x`, `y`).
fn click_pixel(h: &mut Harness<'static, ViewerApp>, x: u32, y: u32) {
    let ppp = h.ctx.pixels_per_point();
    let pos = egui::pos2((x as f32 + 0.5) / ppp, (y as f32 + 0.5) / ppp);
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.step();
    }
    // The list scrolls to the picked row (an animation of some frames).
    for _ in 0..40 {
        h.step();
    }
    h.run();
}

#[test]
fn clicking_the_view_selects_the_organ_under_the_cursor() {
    let path = scenes_dir().join("medical/hra_vh_male_organs.glb");
    let mut h = harness(Some(path));
    let liver = h.state_mut().nodes_mut().find("VH_M_liver").expect("liver");
    h.state_mut().options_mut().render_scale = 1.0;
    let (a, rect) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[liver] = false;
    let (hidden, _) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[liver] = true;
    view_picture(&mut h);
    // The pixel that changes most when the liver is hidden shows the liver.
    let diff = |x: u32, y: u32| {
        let (p, q) = (a.get_pixel(x, y), hidden.get_pixel(x, y));
        (0..3).map(|c| u32::from(p[c].abs_diff(q[c]))).sum::<u32>()
    };
    let (x, y) = (rect.min.y as u32 + 4..rect.max.y as u32 - 4)
        .flat_map(|y| (rect.min.x as u32 + 4..rect.max.x as u32 - 4).map(move |x| (x, y)))
        .max_by_key(|&(x, y)| diff(x, y))
        .unwrap();
    click_pixel(&mut h, x, y);
    let selection = h.state().nodes().selection();
    assert_eq!(selection.len(), 1, "one node picked at ({x}, {y})");
    let picked = selection[0];
    let nodes = h.state().nodes();
    let mut at = Some(picked);
    while at.is_some_and(|i| i != liver) {
        at = nodes.parents[at.unwrap()];
    }
    eprintln!("picked {} at ({x}, {y})", nodes.names[picked]);
    assert_eq!(
        at,
        Some(liver),
        "picked {}, not part of the liver",
        nodes.names[picked]
    );
    // Exactly that node is under the pixel: with it hidden, the same click
    // picks another node (or the sky).
    h.state_mut().nodes_mut().visible[picked] = false;
    view_picture(&mut h);
    click_pixel(&mut h, x, y);
    assert_ne!(
        h.state().nodes().selection(),
        vec![picked],
        "the picked node was not the one drawn there"
    );
    h.state_mut().nodes_mut().visible[picked] = true;
    view_picture(&mut h);
    click_pixel(&mut h, x, y);
    assert_eq!(h.state().nodes().selection(), vec![picked]);
    // Its row is listed (its ancestors expanded) and shown selected.
    assert!(h.state().nodes().is_expanded(liver));
    let name = h.state().nodes().names[picked].clone();
    let row = h.get_by_label(&name);
    assert_eq!(
        row.accesskit_node().toggled(),
        Some(egui::accesskit::Toggled::True),
        "the row is highlighted"
    );
    // A click on the sky clears the selection.
    let sky = (rect.min.y as u32..rect.max.y as u32)
        .flat_map(|y| (rect.min.x as u32..rect.max.x as u32).map(move |x| (x, y)))
        .find(|&(x, y)| {
            let p = a.get_pixel(x, y);
            // SKY_COLOR (0.62, 0.72, 0.86) gamma-encoded.
            p[0].abs_diff(206) <= 2 && p[1].abs_diff(220) <= 2 && p[2].abs_diff(238) <= 2
        })
        .expect("some sky in the view");
    click_pixel(&mut h, sky.0 + 2, sky.1 + 2);
    assert!(
        h.state().nodes().selection().is_empty(),
        "sky clears the selection"
    );
}

/// A scene of `objects` objects of `per` triangles each (one small triangle
/// per grid cell, all facing +z), chained (each the child of the one
/// before) or all roots; `objects` = 1 puts every triangle in one node.
fn grid_scene(name: &str, objects: usize, per: usize, chained: bool) -> sao_scene::Scene {
    let total = objects * per;
    let side = (total as f64).sqrt().ceil() as usize;
    let cell = 1.0 / side as f32;
    let objects = (0..objects)
        .map(|k| {
            let mut o = sao_scene::Object {
                name: format!("n{k}"),
                parent: (chained && k > 0).then(|| k - 1),
                ..Default::default()
            };
            for t in 0..per {
                let c = k * per + t;
                let (x, y) = ((c % side) as f32 * cell, (c / side) as f32 * cell);
                let base = o.positions.len() as u32;
                o.positions.extend([
                    glam::Vec3::new(x, y, 0.0),
                    glam::Vec3::new(x + cell, y, 0.0),
                    glam::Vec3::new(x, y + cell, 0.0),
                ]);
                o.normals.extend([glam::Vec3::Z; 3]);
                o.indices.extend([base, base + 1, base + 2]);
            }
            o
        })
        .collect();
    let mut s = sao_scene::Scene {
        name: name.into(),
        objects,
        ao_radius: 0.05,
        ..Default::default()
    };
    s.view = s.framing_view();
    s
}

/// Median wall time of `frames` continuous viewer frames (UI + render).
fn median_frame_ms(h: &mut Harness<'static, ViewerApp>, frames: usize) -> f64 {
    h.state_mut().options_mut().continuous = true;
    h.step();
    let mut ms: Vec<f64> = (0..frames)
        .map(|_| {
            let t = Instant::now();
            h.step();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    h.state_mut().options_mut().continuous = false;
    ms.sort_by(f64::total_cmp);
    ms[ms.len() / 2]
}

#[test]
fn a_deep_chain_and_many_roots_render_with_work_per_frame_bounded() {
    // 400,000 triangles as one node, as 400,000 roots, and as a
    // 100,000-level chain of 4 triangles each. Frame times are printed (the
    // measurement docs/viewer.md reports), not asserted; the work is.
    let mut h = harness(None);
    let cases = [
        ("one node", grid_scene("one node", 1, 400_000, false)),
        ("400,000 roots", grid_scene("roots", 400_000, 1, false)),
        ("100,000-level chain", grid_scene("chain", 100_000, 4, true)),
    ];
    for (label, scene) in cases {
        let n = scene.objects.len();
        h.state_mut().set_scene(scene);
        let (img, rect) = view_picture(&mut h);
        assert_eq!(h.state().error(), None);
        // Drawn: the grid covers part of the view in its (grey) colour.
        let geometry = changed_fraction(
            &img,
            &image::RgbaImage::from_pixel(
                img.width(),
                img.height(),
                image::Rgba([206, 220, 238, 255]),
            ),
            rect,
        );
        assert!(
            geometry > 0.1,
            "{label}: geometry covers only {geometry:.3} of the view"
        );
        // One propagation visit per node, once per change.
        let nodes = h.state().nodes();
        assert_eq!(nodes.last_propagation_visits(), n as u64, "{label}");
        let before = nodes.propagations();
        let ms = median_frame_ms(&mut h, 5);
        assert_eq!(
            h.state().nodes().propagations(),
            before,
            "{label}: recomputed without a change"
        );
        // Only the rows in view are laid out.
        let rows = h.state().rows_laid_out();
        assert!(rows < 100, "{label}: {rows} rows laid out");
        eprintln!("{label}: {n} nodes, median viewer frame {ms:.1} ms ({rows} rows laid out)");
    }
}

#[test]
fn find_isolate_and_frame_an_organ_from_the_panel() {
    let path = scenes_dir().join("medical/hra_vh_male_organs.glb");
    let mut h = harness(Some(path));
    let find = h.get_by_label("Find:");
    find.click();
    find.type_text("SPLEEN");
    h.run();
    assert!(
        h.query_by_label("VH_M_spleen").is_some(),
        "found, case-insensitive"
    );
    assert!(
        h.query_by_label("VH_M_thymus").is_none(),
        "non-matches are not listed"
    );
    h.get_by_label("VH_M_spleen").click();
    h.run();
    let spleen = h.state_mut().nodes_mut().find("VH_M_spleen").unwrap();
    assert_eq!(h.state().nodes().selection(), vec![spleen]);
    let (a, rect) = view_picture(&mut h);
    h.get_by_label("Isolate").click();
    let (b, _) = view_picture(&mut h);
    let drawn = h.state().nodes().effective().0;
    let subtree = h.state().nodes().selection_subtrees();
    for (i, d) in drawn.iter().enumerate() {
        assert_eq!(*d, subtree.contains(&i), "node {i} drawn: {d}");
    }
    assert!(
        changed_fraction(&a, &b, rect) > 0.01,
        "isolating changed nothing"
    );
    // Framing moves the camera to the spleen: the picture changes again.
    h.get_by_label("Frame").click();
    let (c, _) = view_picture(&mut h);
    assert!(
        changed_fraction(&b, &c, rect) > 0.01,
        "framing changed nothing"
    );
    h.get_by_label("Show all").click();
    h.run();
    assert!(h.state().nodes().effective().0.iter().all(|&d| d));
}

/// `o`'s triangles as a binary STL.
fn binary_stl(o: &sao_scene::Object) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend((o.indices.len() as u32 / 3).to_le_bytes());
    for t in o.indices.chunks_exact(3) {
        b.extend([0u8; 12]);
        for &i in t {
            for c in o.positions[i as usize].to_array() {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

#[test]
fn a_folder_of_stl_organs_opens_as_one_scene_of_one_node_per_file() {
    // The body's organs exported one binary STL per organ, as segmentation
    // tools do, then the folder opened through the file browser.
    let body = sao_scene::load_gltf(scenes_dir().join("medical/hra_vh_male_organs.glb")).unwrap();
    let dir = std::env::temp_dir().join(format!("sao_viewer_stl_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let organs: Vec<&sao_scene::Object> = body
        .objects
        .iter()
        .filter(|o| {
            o.name.contains("kidney") || o.name.contains("spleen") || o.name.contains("pancreas")
        })
        .filter(|o| !o.indices.is_empty())
        .collect();
    assert!(organs.len() >= 3, "{} organs", organs.len());
    for o in &organs {
        std::fs::write(dir.join(format!("{}.stl", o.name)), binary_stl(o)).unwrap();
    }
    let mut h = harness(None);
    let (a, rect) = view_picture(&mut h);
    h.get_by_label("Open…").click();
    h.run();
    *h.state_mut().browser_path_mut() = dir.display().to_string();
    h.get_by_label("Open file").click();
    wait_loaded(&mut h);
    assert_eq!(h.state().error(), None);
    let scene = h.state().scene();
    let mut names: Vec<&str> = organs.iter().map(|o| o.name.as_str()).collect();
    names.sort();
    let got: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(got, names, "one node per file, in file order");
    let triangles: usize = organs.iter().map(|o| o.indices.len() / 3).sum();
    assert_eq!(scene.triangle_count(), triangles);
    let (b, _) = view_picture(&mut h);
    assert!(
        changed_fraction(&a, &b, rect) > 0.05,
        "the organs are not drawn"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn screenshots_render_offscreen_at_a_chosen_width_with_and_without_ao() {
    use clap::Parser;
    let mut h = harness(None);
    let (before, rect) = view_picture(&mut h);
    let dir = std::env::temp_dir().join(format!("sao_viewer_shots_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let view = dir.join("view.png");
    let [vw, vh] = h
        .state_mut()
        .save_screenshot(&view, sao_viewer::ShotOptions::default())
        .expect("view-size screenshot");
    // From the toolbar: twice the view's width, with AO.
    let with = dir.join("with_ao.png");
    *h.state_mut().screenshot_path_mut() = with.display().to_string();
    *h.state_mut().shot_options_mut() = sao_viewer::ShotOptions {
        width: 2 * vw,
        with_ao: Some(true),
    };
    h.get_by_label("Save screenshot").click_accesskit();
    h.run();
    let a = image::open(&with).expect("saved from the UI").to_rgba8();
    assert_eq!(a.dimensions(), (2 * vw, 2 * vh), "2x the view");
    // Without AO at the same size: lighter (AO only darkens).
    let without = dir.join("without_ao.png");
    let size = h
        .state_mut()
        .save_screenshot(
            &without,
            sao_viewer::ShotOptions {
                width: 2 * vw,
                with_ao: Some(false),
            },
        )
        .unwrap();
    assert_eq!(size, [2 * vw, 2 * vh]);
    let b = image::open(&without).unwrap().to_rgba8();
    // Over the geometry (not the sky, which AO leaves alone).
    let geometry: Vec<(u32, u32)> = b
        .enumerate_pixels()
        .filter(|(_, _, p)| {
            p[0].abs_diff(206) > 3 || p[1].abs_diff(220) > 3 || p[2].abs_diff(238) > 3
        })
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(geometry.len() > 1000, "{} geometry pixels", geometry.len());
    let lum = |img: &image::RgbaImage| {
        let m = mean_rgb(img, &geometry);
        (m[0] + m[1] + m[2]) / 3.0
    };
    let (la, lb) = (lum(&a), lum(&b));
    eprintln!(
        "2x screenshot {}x{}: mean luminance with AO {la:.1}, without {lb:.1}",
        a.width(),
        a.height()
    );
    assert!(
        lb > la,
        "without AO ({lb:.1}) is not lighter than with ({la:.1})"
    );
    // AO darkens creases: some geometry pixels are much darker with it.
    let darker = geometry
        .iter()
        .filter(|&&(x, y)| {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            (0..3).all(|c| i32::from(q[c]) - i32::from(p[c]) > 10)
        })
        .count() as f64
        / geometry.len() as f64;
    eprintln!(
        "{:.3} of the geometry is over 10 levels darker with AO",
        darker
    );
    assert!(
        darker > 0.02,
        "only {darker:.3} of the geometry is darker with AO"
    );
    // 2048 wide (the view in this harness is tall: 4096 would exceed 8192 high).
    let wide = dir.join("wide.png");
    let [w, hh] = h
        .state_mut()
        .save_screenshot(
            &wide,
            sao_viewer::ShotOptions {
                width: 2048,
                with_ao: None,
            },
        )
        .unwrap();
    let c = image::open(&wide).unwrap().to_rgba8();
    assert_eq!((w, c.width(), c.height()), (2048, 2048, hh));
    assert_eq!(hh, (2048.0 * f64::from(vh) / f64::from(vw)).round() as u32);
    // Over the device's texture limit: an error, nothing saved.
    let err = h
        .state_mut()
        .save_screenshot(
            &dir.join("huge.png"),
            sao_viewer::ShotOptions {
                width: 20_000,
                with_ao: None,
            },
        )
        .unwrap_err();
    assert!(err.contains("limit"), "{err}");
    // The view renders at its own size again afterwards.
    let (after, _) = view_picture(&mut h);
    let d = mean_abs_diff(&before, &after, rect).unwrap();
    assert!(d < 0.5, "the view changed by {d:.3} after the screenshots");
    // The command line's width is checked.
    assert!(sao_viewer::Cli::try_parse_from(["sao-viewer", "--screenshot-width", "4096"]).is_ok());
    for bad in ["0", "8193", "wide"] {
        assert!(
            sao_viewer::Cli::try_parse_from(["sao-viewer", "--screenshot-width", bad]).is_err(),
            "{bad}"
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_see_through_organ_is_opaque_at_1_hidden_at_0_and_blended_between() {
    let path = scenes_dir().join("medical/hra_vh_male_organs.glb");
    let mut h = harness(Some(path));
    let liver = h.state_mut().nodes_mut().find("VH_M_liver").expect("liver");
    let (opaque, rect) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[liver] = false;
    let (hidden, _) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[liver] = true;
    let mask = changed_pixels(&opaque, &hidden, rect);
    let at = |img: &image::RgbaImage| mean_rgb(img, &mask);
    let dist = |a: [f64; 3], b: [f64; 3]| (0..3).map(|c| (a[c] - b[c]).abs()).sum::<f64>() / 3.0;
    // Through the selection's opacity slider's setter.
    h.state_mut().nodes_mut().select_only(Some(liver));
    h.state_mut().nodes_mut().set_selection_opacity(0.5);
    let (half, _) = view_picture(&mut h);
    let (o, n, m) = (at(&opaque), at(&hidden), at(&half));
    eprintln!("liver pixels: opaque {o:?}, hidden {n:?}, opacity 0.5 {m:?}");
    assert!(
        dist(m, o) > 5.0 && dist(m, n) > 5.0,
        "0.5 is neither opaque nor hidden"
    );
    // Each channel of the blend lies between the two (within rounding).
    for c in 0..3 {
        let (lo, hi) = (o[c].min(n[c]) - 6.0, o[c].max(n[c]) + 6.0);
        assert!(
            (lo..=hi).contains(&m[c]),
            "channel {c}: {m:?} outside {o:?}..{n:?}"
        );
    }
    // Nearly transparent is nearly hidden; 0 is hidden; 1 is the opaque organ.
    h.state_mut().nodes_mut().set_selection_opacity(0.01);
    let (faint, _) = view_picture(&mut h);
    let d = mean_abs_diff(&faint, &hidden, rect).unwrap();
    assert!(d < 1.0, "opacity 0.01 differs from hidden by {d:.3}");
    h.state_mut().nodes_mut().set_selection_opacity(0.0);
    let (zero, _) = view_picture(&mut h);
    let d = mean_abs_diff(&zero, &hidden, rect).unwrap();
    assert!(d < 0.5, "opacity 0 differs from hidden by {d:.3}");
    h.state_mut().nodes_mut().set_selection_opacity(1.0);
    let (one, _) = view_picture(&mut h);
    let d = mean_abs_diff(&one, &opaque, rect).unwrap();
    assert!(d < 0.5, "opacity 1 differs from opaque by {d:.3}");
    // SAO does not see a see-through organ: the AO-only view with the liver
    // at 0.5 is the AO-only view with it hidden (and differs from it opaque).
    h.state_mut().options_mut().mode = ViewMode::AoOnly;
    let (ao_opaque, _) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[liver] = false;
    let (ao_hidden, _) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[liver] = true;
    h.state_mut().nodes_mut().set_selection_opacity(0.5);
    let (ao_half, _) = view_picture(&mut h);
    let d = mean_abs_diff(&ao_half, &ao_hidden, rect).unwrap();
    assert!(
        d < 0.5,
        "AO with a see-through liver differs from AO without it by {d:.3}"
    );
    assert!(changed_fraction(&ao_opaque, &ao_hidden, rect) > 0.005);
}

/// A square of side 1 in the plane z = `z`, offset by `x`, of `color`.
fn square(name: &str, x: f32, z: f32, color: [f32; 4]) -> sao_scene::Object {
    let p = |a: f32, b: f32| glam::Vec3::new(x + a, b, z);
    sao_scene::Object {
        name: name.into(),
        positions: vec![p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)],
        normals: vec![glam::Vec3::Z; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
        color: Some(color),
        ..Default::default()
    }
}

#[test]
fn see_through_objects_blend_independently_of_draw_order() {
    // An opaque wall behind two overlapping see-through squares: drawn red
    // then green, and green then red (the objects' order in the scene is
    // their draw order), the pictures agree.
    let wall = square("wall", -1.0, -1.0, [0.8, 0.8, 0.8, 1.0]);
    let red = square("red", -0.6, 0.0, [0.9, 0.05, 0.05, 1.0]);
    let green = square("green", -0.2, 0.3, [0.05, 0.9, 0.05, 1.0]);
    let mut wall = wall;
    for p in &mut wall.positions {
        *p = glam::Vec3::new(p.x * 3.0, p.y * 3.0 - 1.0, p.z);
    }
    let scene = |objects: Vec<sao_scene::Object>| {
        let mut s = sao_scene::Scene {
            name: "squares".into(),
            objects,
            ao_radius: 0.1,
            ..Default::default()
        };
        s.view = sao_scene::View {
            eye: glam::DVec3::new(0.0, 0.5, 4.0),
            target: glam::DVec3::new(0.0, 0.5, 0.0),
            fov_y: 0.9,
            near: 0.1,
            far: 100.0,
        };
        s
    };
    let mut h = harness(None);
    let mut pictures = Vec::new();
    for order in [
        vec![wall.clone(), red.clone(), green.clone()],
        vec![wall.clone(), green.clone(), red.clone()],
    ] {
        h.state_mut().set_scene(scene(order));
        let (opaque, rect) = view_picture(&mut h);
        let nodes = h.state_mut().nodes_mut();
        for name in ["red", "green"] {
            let i = nodes.find(name).unwrap();
            nodes.set_opacity(i, 0.6);
        }
        let (blended, _) = view_picture(&mut h);
        assert!(
            changed_fraction(&opaque, &blended, rect) > 0.05,
            "the squares did not become see-through"
        );
        pictures.push((blended, rect));
    }
    let ((a, rect), (b, _)) = (&pictures[0], &pictures[1]);
    let d = mean_abs_diff(a, b, *rect).unwrap();
    eprintln!("red-then-green vs green-then-red: mean abs diff {d:.4}");
    assert!(d < 0.5, "the blend depends on draw order ({d:.3})");
}

/// A quad of corners `a`, `b`, `c`, `a + c - b`, of normal `n`.
fn quad(
    name: &str,
    a: glam::Vec3,
    b: glam::Vec3,
    c: glam::Vec3,
    n: glam::Vec3,
) -> sao_scene::Object {
    sao_scene::Object {
        name: name.into(),
        positions: vec![a, b, c, a + c - b],
        normals: vec![n; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
        ..Default::default()
    }
}

/// A fin (x = 0, 1 tall) standing on a 4 x 4 ground (y = 0), seen from above
/// at an angle.
fn fin_scene() -> sao_scene::Scene {
    use glam::Vec3;
    let ground = quad(
        "ground",
        Vec3::new(-2.0, 0.0, -2.0),
        Vec3::new(2.0, 0.0, -2.0),
        Vec3::new(2.0, 0.0, 2.0),
        Vec3::Y,
    );
    let fin = quad(
        "fin",
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::X,
    );
    let mut scene = sao_scene::Scene {
        name: "fin".into(),
        objects: vec![ground, fin],
        ao_radius: 0.5,
        ..Default::default()
    };
    scene.view = sao_scene::View {
        eye: glam::DVec3::new(1.5, 2.5, 3.0),
        target: glam::DVec3::ZERO,
        fov_y: 0.9,
        near: 0.05,
        far: 100.0,
    };
    scene
}

#[test]
fn a_clip_leaves_no_occlusion_from_what_it_cuts_away() {
    // A fin standing on the ground darkens the ground along its foot. A
    // plane just above the ground cuts the fin away: the AO must then be
    // the AO without the fin (no dark band from geometry no longer drawn).
    let scene = fin_scene();
    let mut h = harness(None);
    h.state_mut().set_scene(scene);
    h.state_mut().options_mut().mode = ViewMode::AoOnly;
    let (with_fin, rect) = view_picture(&mut h);
    let fin = h.state_mut().nodes_mut().find("fin").unwrap();
    h.state_mut().nodes_mut().visible[fin] = false;
    let (without_fin, _) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[fin] = true;
    assert!(
        changed_fraction(&with_fin, &without_fin, rect) > 0.02,
        "the fin casts no AO to compare"
    );
    // From the panel: open Clipping, switch plane 1 on; then put it just
    // above the ground (y from 0 to 1: 1% up), keeping the side below.
    h.get_by_label("Clipping").click();
    h.run();
    h.get_by_label("clip 1").click();
    h.run();
    assert!(h.state_mut().clip_mut()[0].enabled);
    h.state_mut().clip_mut()[0] = sao_viewer::ClipSetting {
        enabled: true,
        axis: sao_viewer::ClipAxis::Y,
        at: 0.01,
        flip: true,
        ..Default::default()
    };
    let (clipped, _) = view_picture(&mut h);
    let d = mean_abs_diff(&clipped, &without_fin, rect).unwrap();
    eprintln!("AO with the fin clipped away vs without the fin: {d:.4}");
    assert!(d < 0.5, "the clipped fin still darkens the ground ({d:.3})");
    // Switched off, the fin and its AO are back.
    h.state_mut().clip_mut()[0].enabled = false;
    let (back, _) = view_picture(&mut h);
    assert!(mean_abs_diff(&back, &with_fin, rect).unwrap() < 0.5);
}

#[test]
fn a_clip_through_the_body_shows_its_inside() {
    let path = scenes_dir().join("medical/hra_vh_male_organs.glb");
    let mut h = harness(Some(path));
    let (a, rect) = view_picture(&mut h);
    // A coronal cut through the middle, keeping the back half.
    h.state_mut().clip_mut()[0] = sao_viewer::ClipSetting {
        enabled: true,
        axis: sao_viewer::ClipAxis::Z,
        at: 0.5,
        flip: true,
        ..Default::default()
    };
    let planes = h.state().clip_planes();
    assert_eq!(planes.planes().len(), 1);
    let (b, _) = view_picture(&mut h);
    let changed = changed_fraction(&a, &b, rect);
    eprintln!("coronal cut: {changed:.3} of the view changed");
    assert!(
        changed > 0.02,
        "the cut changed only {changed:.3} of the view"
    );
    // The cut keeps what lies behind the plane and drops what lies in front.
    let scene = h.state().scene();
    let (lo, hi) = scene.bounds().unwrap();
    let mid = scene.origin.z + 0.5 * f64::from(lo.z + hi.z);
    let p = |z: f64| glam::DVec3::new(0.0, 0.0, z);
    assert!(planes.keeps(p(mid - 0.1)) && !planes.keeps(p(mid + 0.1)));
}

/// An opaque wall (3 x 3, z = -1, x in -1.5..1.5, y in -1..2) behind a pane
/// (1 x 1, z = 0.5, x in -0.5..0.5, y in 0..1), seen from (0, 0.5, 4)
/// looking down -z at (0, 0.5, 0), vertical field of view 0.9.
fn wall_and_pane() -> sao_scene::Scene {
    let mut wall = square("wall", -0.5, -1.0, [0.8, 0.8, 0.8, 1.0]);
    for p in &mut wall.positions {
        *p = glam::Vec3::new(p.x * 3.0, p.y * 3.0 - 1.0, p.z);
    }
    let pane = square("pane", -0.5, 0.5, [0.1, 0.3, 0.9, 1.0]);
    let mut s = sao_scene::Scene {
        name: "wall and pane".into(),
        objects: vec![wall, pane],
        ao_radius: 0.1,
        ..Default::default()
    };
    s.view = sao_scene::View {
        eye: glam::DVec3::new(0.0, 0.5, 4.0),
        target: glam::DVec3::new(0.0, 0.5, 0.0),
        fov_y: 0.9,
        near: 0.1,
        far: 100.0,
    };
    s
}

/// A press and release at `pos` (points) with `modifiers` held.
fn click_at(h: &mut Harness<'static, ViewerApp>, pos: egui::Pos2, modifiers: egui::Modifiers) {
    h.event(egui::Event::ModifiersChanged(modifiers));
    h.event(egui::Event::PointerMoved(pos));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers,
        });
    }
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.step();
    h.run();
}

/// A primary-button drag from `from` by `by` points (in 4 moves), with `modifiers` held.
fn drag_by(
    h: &mut Harness<'static, ViewerApp>,
    from: egui::Pos2,
    by: egui::Vec2,
    modifiers: egui::Modifiers,
) {
    h.event(egui::Event::ModifiersChanged(modifiers));
    h.event(egui::Event::PointerMoved(from));
    h.event(egui::Event::PointerButton {
        pos: from,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers,
    });
    for k in 1..=4 {
        h.event(egui::Event::PointerMoved(from + by * (k as f32 / 4.0)));
    }
    h.event(egui::Event::PointerButton {
        pos: from + by,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers,
    });
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.step();
    h.run();
}

#[test]
fn a_ctrl_drag_moves_a_clip_plane_along_its_normal_and_face_camera_turns_it() {
    use glam::DVec3;
    let scene = wall_and_pane();
    let (eye, target, fov) = (scene.view.eye, scene.view.target, scene.view.fov_y);
    let mut h = harness(None);
    h.state_mut().set_scene(scene);
    h.run();
    h.get_by_label("Clipping").click();
    h.run();
    assert!(
        h.query_by_label_contains("Ctrl-drag moves clip 1")
            .is_some(),
        "no hint in the panel"
    );
    let scene = h.state().scene().clone();
    let (lo, hi) = scene.bounds().unwrap();
    let centre = 0.5 * (lo + hi).as_dvec3();
    let rect = h.state().view_rect().unwrap();
    let camera = h.state().camera().view();
    // A free plane of normal +x, 0.2 right of the centre; the target's foot
    // on it lies at the target's depth (4), where one point of the view
    // spans 2 * 4 * tan(fov / 2) / height world units.
    h.state_mut().clip_mut()[0] = sao_viewer::ClipSetting {
        enabled: true,
        axis: sao_viewer::ClipAxis::Free,
        normal: DVec3::X,
        offset: 0.2,
        ..Default::default()
    };
    h.run();
    let per_point = 2.0 * (target - eye).length() * (0.5 * fov).tan() / f64::from(rect.height());
    let ctrl = egui::Modifiers::COMMAND;
    drag_by(&mut h, rect.center(), egui::vec2(40.0, 0.0), ctrl);
    let c = h.state_mut().clip_mut()[0];
    let expected = 0.2 + 40.0 * per_point;
    eprintln!(
        "free plane after a 40-point drag right: offset {:.5} (expected {expected:.5})",
        c.offset
    );
    assert!(
        (c.offset - expected).abs() < 1e-3 * expected,
        "offset {} after the drag, expected {expected}",
        c.offset
    );
    assert_eq!(c.normal, DVec3::X, "the drag turned the plane");
    assert_eq!(
        h.state().camera().view(),
        camera,
        "the drag moved the camera"
    );
    // A preset (x, at 0.5) dragged left: its position drops by the same
    // distance over the scene's width.
    h.state_mut().clip_mut()[0] = sao_viewer::ClipSetting {
        enabled: true,
        axis: sao_viewer::ClipAxis::X,
        at: 0.5,
        ..Default::default()
    };
    h.run();
    drag_by(&mut h, rect.center(), egui::vec2(-40.0, 0.0), ctrl);
    let at = h.state_mut().clip_mut()[0].at;
    let expected = 0.5 - 40.0 * per_point / f64::from(hi.x - lo.x);
    assert!(
        (at - expected).abs() < 1e-3,
        "preset at {at}, expected {expected}"
    );
    // Without Ctrl the same drag turns the camera and leaves the plane.
    drag_by(
        &mut h,
        rect.center(),
        egui::vec2(-40.0, 0.0),
        egui::Modifiers::NONE,
    );
    assert_eq!(h.state_mut().clip_mut()[0].at, at);
    assert_ne!(h.state().camera().view(), camera);
    h.get_by_label("Reset camera").click();
    h.run();
    assert_eq!(h.state().camera().view().eye, camera.eye);

    // Plane 2 made free in the panel's terms, then "Face camera 2": its
    // normal is the view direction, through the scene's centre.
    h.state_mut().clip_mut()[0].enabled = false;
    h.state_mut().clip_mut()[1] = sao_viewer::ClipSetting {
        axis: sao_viewer::ClipAxis::Free,
        normal: DVec3::Y,
        ..Default::default()
    };
    h.run();
    h.get_by_label("Face camera 2").click();
    h.run();
    let forward = (target - eye).normalize();
    let c = h.state_mut().clip_mut()[1];
    assert!(c.enabled, "facing the camera switches the plane on");
    assert!(
        (c.normal.normalize() - forward).length() < 1e-9,
        "normal {} is not the view direction {forward}",
        c.normal
    );
    assert!(
        c.offset.abs() < 1e-9,
        "not through the centre: {}",
        c.offset
    );
    let planes = h.state().clip_planes();
    assert!(planes.keeps(centre + 0.1 * forward) && !planes.keeps(centre - 0.1 * forward));
    // It cuts the pane (in front of the centre) in the prepass: the wall is
    // drawn where the pane was; and in the truth's clipped triangles.
    let [w, hgt] = h.state().render_size();
    let hit = h
        .state_mut()
        .probe(w / 2, hgt / 2)
        .unwrap()
        .nearest()
        .unwrap();
    assert_eq!(scene.objects[hit.object].name, "wall");
    let clipped = planes.clip_scene(&scene);
    assert!(
        clipped.objects[1].indices.is_empty(),
        "the pane survives in the truth"
    );
    assert_eq!(clipped.objects[0].indices, scene.objects[0].indices);
    // Dragging a plane that faces the camera: up pushes it away, one point
    // of drag per point of the view at its depth (5 - 0.25 ... the target's
    // foot on it lies at z = centre.z).
    h.state_mut().set_clip_target(1);
    h.run();
    drag_by(&mut h, rect.center(), egui::vec2(0.0, -30.0), ctrl);
    let depth = eye.z - centre.z;
    let expected = 30.0 * 2.0 * depth * (0.5 * fov).tan() / f64::from(rect.height());
    let offset = h.state_mut().clip_mut()[1].offset;
    assert!(
        (offset - expected).abs() < 1e-3 * expected,
        "facing plane offset {offset}, expected {expected}"
    );
    // Ctrl-click on the wall (right of the pane, which spans about 70
    // points either side of the centre): the plane faces the camera through
    // the wall's point there (z = -1): offset -1 - centre.z along -z.
    let on_wall = rect.center() + egui::vec2(88.0, 0.0);
    assert!(rect.contains(on_wall), "{rect:?}");
    click_at(&mut h, on_wall, ctrl);
    let c = h.state_mut().clip_mut()[1];
    let expected = -(-1.0 - centre.z);
    assert!(
        (c.offset - expected).abs() < 1e-3,
        "Ctrl-click offset {}, expected {expected}",
        c.offset
    );
    assert!((c.normal.normalize() - forward).length() < 1e-9);
}

#[test]
fn a_click_picks_the_nearest_see_through_organ_and_alt_click_picks_through_it() {
    let mut h = harness(None);
    h.state_mut().set_scene(wall_and_pane());
    h.run();
    let (wall, pane) = (0, 1);
    let centre = h.state().view_rect().unwrap().center();
    let alt = egui::Modifiers::ALT;
    let none = egui::Modifiers::NONE;
    let picked = |h: &mut Harness<'static, ViewerApp>, modifiers| {
        click_at(h, centre, modifiers);
        h.state().nodes().selection()
    };
    // Opaque pane in front of the wall: the pane, with or without Alt.
    assert_eq!(picked(&mut h, none), vec![pane]);
    assert_eq!(picked(&mut h, alt), vec![pane]);
    // The pane see-through (left out of the prepass and its object ids): a
    // click still selects it, Alt-click the opaque wall behind it.
    h.state_mut().nodes_mut().set_opacity(pane, 0.4);
    h.run();
    assert_eq!(picked(&mut h, none), vec![pane], "the see-through pane");
    assert_eq!(picked(&mut h, alt), vec![wall], "through the pane");
    // The panel's box swaps the two.
    h.get_by_label("Click picks through see-through").click();
    h.run();
    assert!(*h.state_mut().pick_through_mut());
    assert_eq!(picked(&mut h, none), vec![wall]);
    assert_eq!(picked(&mut h, alt), vec![pane]);
    *h.state_mut().pick_through_mut() = false;
    // A see-through wall behind an opaque pane: the pane is nearer.
    h.state_mut().nodes_mut().set_opacity(pane, 1.0);
    h.state_mut().nodes_mut().set_opacity(wall, 0.4);
    h.run();
    assert_eq!(
        picked(&mut h, none),
        vec![pane],
        "the wall is behind the pane"
    );
    // Beside the pane only the see-through wall is there: a click selects
    // it, Alt-click finds nothing opaque (sky) and clears the selection.
    let rect = h.state().view_rect().unwrap();
    let beside = rect.center() + egui::vec2(88.0, 0.0);
    click_at(&mut h, beside, none);
    assert_eq!(h.state().nodes().selection(), vec![wall]);
    click_at(&mut h, beside, alt);
    assert!(h.state().nodes().selection().is_empty());
    // A clipped-away see-through pane is not picked.
    h.state_mut().nodes_mut().set_opacity(wall, 1.0);
    h.state_mut().nodes_mut().set_opacity(pane, 0.4);
    h.state_mut().clip_mut()[0] = sao_viewer::ClipSetting {
        enabled: true,
        axis: sao_viewer::ClipAxis::Z,
        at: 0.2,
        flip: true,
        ..Default::default()
    };
    h.run();
    assert_eq!(picked(&mut h, none), vec![wall], "the pane is clipped away");
}

/// The effects graph's display transforms, written out here from their
/// definitions (sao-graph's `display`: 1 - exp(-x), gamma 2.2, when it
/// tone-maps; plain gamma 2.2 otherwise): level (0..=255) to linear radiance.
fn graph_decode(level: f64, tonemap: bool) -> f64 {
    let m = (level / 255.0).powf(2.2);
    if tonemap {
        -(1.0 - m).max(1e-6).ln()
    } else {
        m
    }
}

/// Linear radiance to a level, the inverse of [`graph_decode`].
fn graph_encode(c: f64, tonemap: bool) -> f64 {
    let m = if tonemap {
        1.0 - (-c.max(0.0)).exp()
    } else {
        c
    };
    255.0 * m.clamp(0.0, 1.0).powf(1.0 / 2.2)
}

#[test]
fn the_effects_view_honours_colours_opacity_and_clipping() {
    let mut h = harness(None);
    h.state_mut().set_scene(wall_and_pane());
    h.state_mut().options_mut().mode = ViewMode::SceneEffects;
    h.run();
    assert!(
        h.query_by_label_contains("nodes drawn as AO only are shaded")
            .is_some(),
        "the panel does not say what the effects view leaves out"
    );
    let pane = 1;
    let shot = |h: &mut Harness<'static, ViewerApp>| {
        h.run();
        let view = h.state().view_image().unwrap();
        let raw = h.state().effects_picture().unwrap();
        (view, raw)
    };
    let whole = |img: &image::RgbaImage| {
        egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(img.width() as f32, img.height() as f32),
        )
    };
    for tonemap in [false, true] {
        // The default effects shade plainly; environment lighting tone-maps.
        h.state_mut().effects_mut().environment =
            tonemap.then_some(sao_scene::effects::EnvironmentEffect {
                environment: sao_scene::effects::Environment::Sky,
                intensity: 1.0,
            });
        let (own, raw) = shot(&mut h);
        h.state_mut().nodes_mut().visible[pane] = false;
        let (hidden, raw_hidden) = shot(&mut h);
        h.state_mut().nodes_mut().visible[pane] = true;
        let all = whole(&own);
        let mask = changed_pixels(&own, &hidden, all);
        assert!(mask.len() > 200, "the pane covers {} px", mask.len());
        // Off the pane (the wall is grey 0.8, the graph's own material, and
        // the sky) the view is the graph's picture: the round trip through
        // the composite's decode and encode changes nothing.
        let d = mean_abs_diff(&hidden, &raw_hidden, all).unwrap();
        eprintln!("tonemap {tonemap}: view vs graph picture off the pane: {d:.3}");
        assert!(d < 0.5, "the composite changed the grey wall by {d:.3}");
        // The pane in its own blue (linear 0.1, 0.3, 0.9), not the graph's grey.
        let m = mean_rgb(&own, &mask);
        eprintln!("tonemap {tonemap}: the pane's own colour {m:?}");
        assert!(m[2] > m[0] + 30.0 && m[2] > m[1] + 10.0, "{m:?}");
        // A colour edit: each channel is the graph's radiance times the
        // colour over its grey 0.8.
        let tint = [0.8, 0.4, 0.2];
        h.state_mut().nodes_mut().set_color(pane, tint);
        let (tinted, raw_tinted) = shot(&mut h);
        assert!(mean_abs_diff(&raw, &raw_tinted, all).unwrap() < 0.5);
        let err = mask
            .iter()
            .map(|&(x, y)| {
                let (got, graph) = (tinted.get_pixel(x, y), raw.get_pixel(x, y));
                (0..3)
                    .map(|c| {
                        let lin = graph_decode(f64::from(graph[c]), tonemap);
                        let want = graph_encode(lin * f64::from(tint[c]) / 0.8, tonemap);
                        (f64::from(got[c]) - want).abs()
                    })
                    .sum::<f64>()
                    / 3.0
            })
            .sum::<f64>()
            / mask.len() as f64;
        eprintln!("tonemap {tonemap}: tinted pane vs predicted: mean |error| {err:.3} levels");
        assert!(err < 2.0, "the tinted pane is {err:.2} levels off");
        h.get_by_label("Reset colours").click();
        // See-through: the graph sees only the wall (its picture is the one
        // without the pane), the pane is blended over it.
        h.state_mut().nodes_mut().set_opacity(pane, 0.5);
        let (half, raw_half) = shot(&mut h);
        let d = mean_abs_diff(&raw_half, &raw_hidden, all).unwrap();
        assert!(
            d < 0.5,
            "the graph still draws the see-through pane ({d:.3})"
        );
        let (o, n, b) = (
            mean_rgb(&own, &mask),
            mean_rgb(&hidden, &mask),
            mean_rgb(&half, &mask),
        );
        eprintln!("tonemap {tonemap}: pane opaque {o:?}, hidden {n:?}, opacity 0.5 {b:?}");
        let dist = |a: [f64; 3], c: [f64; 3]| (0..3).map(|k| (a[k] - c[k]).abs()).sum::<f64>();
        assert!(dist(b, o) > 5.0 && dist(b, n) > 5.0, "0.5 is not a blend");
        for c in 0..3 {
            let (lo, hi) = (o[c].min(n[c]) - 6.0, o[c].max(n[c]) + 6.0);
            assert!(
                (lo..=hi).contains(&b[c]),
                "channel {c}: {b:?} outside {o:?}..{n:?}"
            );
        }
        h.state_mut().nodes_mut().set_opacity(pane, 0.0);
        let (zero, _) = shot(&mut h);
        assert!(mean_abs_diff(&zero, &hidden, all).unwrap() < 0.5);
        h.state_mut().nodes_mut().set_opacity(pane, 1.0);
    }
    // Picking works in this view too.
    let centre = h.state().view_rect().unwrap().center();
    click_at(&mut h, centre, egui::Modifiers::NONE);
    assert_eq!(h.state().nodes().selection(), vec![pane]);

    // Clipping: a plane just above the ground cuts the fin away, and the
    // picture is the one without the fin (no fin, no AO from it).
    h.state_mut().set_scene(fin_scene());
    h.state_mut().options_mut().mode = ViewMode::SceneEffects;
    let (with_fin, rect) = view_picture(&mut h);
    let fin = h.state_mut().nodes_mut().find("fin").unwrap();
    h.state_mut().nodes_mut().visible[fin] = false;
    let (without_fin, _) = view_picture(&mut h);
    h.state_mut().nodes_mut().visible[fin] = true;
    assert!(changed_fraction(&with_fin, &without_fin, rect) > 0.02);
    h.state_mut().clip_mut()[0] = sao_viewer::ClipSetting {
        enabled: true,
        axis: sao_viewer::ClipAxis::Y,
        at: 0.01,
        flip: true,
        ..Default::default()
    };
    let (clipped, _) = view_picture(&mut h);
    let d = mean_abs_diff(&clipped, &without_fin, rect).unwrap();
    eprintln!("effects view, fin clipped away vs without the fin: {d:.4}");
    assert!(d < 0.5, "the effects view ignores the clip ({d:.3})");
}

#[test]
fn the_scene_panel_resizes_by_its_edge_and_long_names_never_widen_it() {
    let mut h = harness(None);
    h.set_size(egui::vec2(1400.0, 560.0));
    h.run();
    let default = sao_viewer::SCENE_PANEL_DEFAULT;
    let rect0 = h.state().view_rect().unwrap();
    // The panel starts at its default width (egui adds its frame's margin).
    assert!(
        (default..=default + 16.0).contains(&rect0.min.x),
        "view at {rect0:?}"
    );
    let scale = h.state_mut().options_mut().render_scale;
    let ppp = h.ctx.pixels_per_point();
    // The view keeps the rest of the window: it begins at the panel's edge
    // (`at`, within egui's frame margin: the width a drag stops at is the
    // pointer's position, the range's bounds and the default are widths
    // without that margin), ends where it ended, and renders at its width.
    let margin = rect0.min.x - default;
    let check = |h: &mut Harness<'static, ViewerApp>, at: std::ops::RangeInclusive<f32>| {
        let r = h.state().view_rect().unwrap();
        assert!(
            (at.start() - 1.0..=at.end() + 1.0).contains(&r.min.x),
            "view at {r:?}, expected from {at:?}"
        );
        assert!((r.max.x - rect0.max.x).abs() <= 1.0, "{r:?} vs {rect0:?}");
        let w = h.state().render_size()[0];
        let want = (r.width() * scale * ppp).round() as u32;
        assert!(w.abs_diff(want) <= 1, "rendered {w} px for a {r:?} view");
    };
    // Nodes with 300-character names, chained 12 deep: the panel keeps its
    // width (names are elided), so the view keeps its place.
    let mut scene = grid_scene("long names", 12, 4, true);
    for (k, o) in scene.objects.iter_mut().enumerate() {
        o.name = format!("n{k}_{}", "organ".repeat(60));
    }
    let long = scene.objects[0].name.clone();
    h.state_mut().set_scene(scene);
    for k in 0..12 {
        h.state_mut().nodes_mut().set_expanded(k, true);
    }
    h.run();
    assert_eq!(
        h.state().view_rect(),
        Some(rect0),
        "long names moved the view"
    );
    let row = h.get_by_label(&long).rect();
    assert!(row.max.x <= rect0.min.x, "the name's row reaches {row:?}");
    // The panel's edge, found as a user would: where the pointer shows the
    // resize cursor, between the panel and the view.
    let handle = |h: &mut Harness<'static, ViewerApp>| {
        let view = h.state().view_rect().unwrap().min.x;
        (0..16)
            .map(|k| view - 16.0 + k as f32)
            .find(|&x| {
                h.event(egui::Event::PointerMoved(egui::pos2(x, 300.0)));
                h.step();
                h.step();
                // (East or west only at the range's bounds.)
                matches!(
                    h.output().platform_output.cursor_icon,
                    egui::CursorIcon::ResizeHorizontal
                        | egui::CursorIcon::ResizeEast
                        | egui::CursorIcon::ResizeWest
                )
            })
            .unwrap_or_else(|| panic!("no resize handle left of {view}"))
    };
    // Dragged, the panel's edge follows the pointer within its range.
    let (max, min) = (
        sao_viewer::scene_panel_max(1400.0),
        sao_viewer::SCENE_PANEL_MIN,
    );
    for (to, at) in [
        (400.0, 400.0..=400.0 + margin),
        (1300.0, max + margin..=max + margin),
        (0.0, min + margin..=min + margin),
    ] {
        let from = handle(&mut h);
        drag_by(
            &mut h,
            egui::pos2(from, 300.0),
            egui::vec2(to - from, 0.0),
            egui::Modifiers::NONE,
        );
        h.remove_cursor();
        h.run();
        check(&mut h, at);
    }
    // At its narrowest the panel's longest rows wrap: the Clipping section
    // with a free plane (normal, offset and button) does not widen it.
    h.state_mut().clip_mut()[0] = sao_viewer::ClipSetting {
        enabled: true,
        axis: sao_viewer::ClipAxis::Free,
        ..Default::default()
    };
    h.get_by_label("Clipping").click();
    h.run();
    assert!(h.query_by_label("Face camera 1").is_some());
    check(&mut h, min + margin..=min + margin);
    assert_eq!(
        sao_viewer::scene_panel_max(1400.0),
        sao_viewer::SCENE_PANEL_MAX
    );
    assert_eq!(sao_viewer::scene_panel_max(900.0), 360.0);
}
