//! Temporal accumulation: off costs nothing; a still view converges toward
//! the same estimator with frames x taps; a camera cut, a resize and a
//! settings change reset the history; a surface uncovered by a camera move
//! is not given the occluder's history; outputs stay finite.

use crate::common;

use common::gpu;
use glam::DVec3;
use sao::{SaoPass, SaoSettings};
use sao_bench::scenes::SceneRun;
use sao_scene::View;

const W: u32 = 160;
const H: u32 = 90;

fn run(view: Option<View>) -> SceneRun {
    let scene = sao_scene::procedural::box_on_plane();
    let mut r = SceneRun::of_scene(gpu(), &scene, W, H, false, false).expect("scene run");
    if let Some(v) = view {
        r.view = v;
    }
    r
}

fn frame(r: &mut SceneRun, s: &SaoSettings) -> Vec<f32> {
    r.render(gpu(), s, false).expect("render");
    r.visibility(gpu())
}

/// The authors' constants (strong darkening, so history mistakes show), the
/// raw estimator (the blur would hide what accumulation does).
fn settings(samples: u32, temporal: Option<u32>) -> SaoSettings {
    SaoSettings {
        radius: 1.0,
        samples,
        temporal,
        blur: false,
        ..SaoSettings::preset(sao::Quality::Authors)
    }
}

/// Mean |a - b| over pixels where `keep`.
fn mean_diff(a: &[f32], b: &[f32], keep: &[bool]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for i in 0..a.len() {
        if keep[i] {
            sum += f64::from((a[i] - b[i]).abs());
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

#[test]
fn off_allocates_nothing_and_on_records_no_extra_pass() {
    let mut off = run(None);
    let a = frame(&mut off, &settings(5, None));
    assert_eq!(off.node.frames_accumulated(), 0);
    let mut on = run(None);
    let b = frame(&mut on, &settings(5, Some(8)));
    // The step runs inside the sampling pass: the same passes as without.
    assert_eq!(on.node.passes(), off.node.passes());
    assert_eq!(on.node.frames_accumulated(), 1);
    // Two Rg32Uint histories (8 bytes a texel) at the working size.
    assert_eq!(
        on.node.allocated_bytes() - off.node.allocated_bytes(),
        2 * 8 * u64::from(W * H)
    );
    // The first accumulated frame is the plain estimator (the same taps; the
    // 2x2 smoothing then acts on obscurance rather than visibility, which
    // differs only where max(0, 1 - o) clips).
    let far = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (*x - *y).abs() > 0.01)
        .count();
    let mean = mean_diff(&a, &b, &vec![true; a.len()]);
    assert!(
        far * 100 <= a.len() && mean < 1e-3,
        "first frame differs: {far} px over 0.01, mean {mean}"
    );
}

#[test]
fn a_still_view_converges_toward_frames_times_taps() {
    // Against a dense single frame (99 taps): 8 frames of 3 taps must be as
    // close as one frame of 24, and much closer than one frame of 3.
    let mut dense = run(None);
    let reference = frame(&mut dense, &settings(99, None));
    let keep = dense.geometry(gpu());
    let mut r24 = run(None);
    let s24 = frame(&mut r24, &settings(24, None));
    let mut r3 = run(None);
    let s3 = frame(&mut r3, &settings(3, None));
    let mut acc = run(None);
    let mut out = Vec::new();
    for _ in 0..8 {
        out = frame(&mut acc, &settings(3, Some(64)));
    }
    assert_eq!(acc.node.frames_accumulated(), 8);
    let (e1, e8, e24) = (
        mean_diff(&s3, &reference, &keep),
        mean_diff(&out, &reference, &keep),
        mean_diff(&s24, &reference, &keep),
    );
    let to_24 = mean_diff(&out, &s24, &keep);
    eprintln!(
        "mean |A - A(s = 99)|: s = 3 {e1:.4}, 8 frames of s = 3 {e8:.4}, s = 24 {e24:.4}; 8 x 3 vs 24: {to_24:.4}"
    );
    assert!(to_24 <= 0.01, "8 frames of 3 taps are {to_24} from 24 taps");
    assert!(
        e8 < 0.5 * e1,
        "accumulation must reduce the error ({e1} -> {e8})"
    );
    // And it keeps converging: 24 more frames bring it closer still.
    for _ in 0..24 {
        out = frame(&mut acc, &settings(3, Some(64)));
    }
    let e32 = mean_diff(&out, &reference, &keep);
    eprintln!("32 frames of s = 3: {e32:.4} (one frame of s = 24: {e24:.4})");
    assert!(e32 < 0.6 * e8, "32 frames ({e32}) must beat 8 ({e8})");
}

#[test]
fn cuts_resizes_and_settings_changes_reset_the_history() {
    let s = settings(3, Some(32));
    let mut acc = run(None);
    for _ in 0..6 {
        frame(&mut acc, &s);
    }
    // A cut: the camera jumps to the other side. The first frame after it
    // must equal a fresh node's first frame there, bit for bit.
    let mut other = acc.view;
    other.eye = DVec3::new(-other.eye.x, other.eye.y, -other.eye.z);
    acc.view = other;
    let after_cut = frame(&mut acc, &s);
    assert_eq!(acc.node.frames_accumulated(), 1, "the cut resets");
    let mut fresh = run(Some(other));
    let first = frame(&mut fresh, &s);
    assert_eq!(after_cut, first, "history from before the cut is visible");
    // A settings change and an explicit reset start again too.
    frame(&mut acc, &s);
    assert_eq!(acc.node.frames_accumulated(), 2);
    frame(
        &mut acc,
        &SaoSettings {
            intensity: 0.5,
            ..s
        },
    );
    assert_eq!(acc.node.frames_accumulated(), 1);
    acc.node.reset_history();
    frame(
        &mut acc,
        &SaoSettings {
            intensity: 0.5,
            ..s
        },
    );
    assert_eq!(acc.node.frames_accumulated(), 1);
    // Forgetting the camera transform is a typed error, not a silent reset.
    let depth = &acc.targets.depth;
    let r = acc.node.prepare(
        &gpu().device,
        &gpu().queue,
        &sao::SaoInputs {
            depth,
            normals: None,
            second_layer: None,
        },
        &acc.camera,
        &s,
    );
    assert!(
        matches!(
            r,
            Err(sao::SaoError::InvalidSetting {
                name: "temporal",
                ..
            })
        ),
        "{r:?}"
    );
}

#[test]
fn an_uncovered_surface_does_not_inherit_the_occluders_history() {
    // Accumulate on a still view, then slide the camera sideways (a small
    // move, not a cut): the floor uncovered beside the box had the box in its
    // history. It must read like a fresh frame there, not like the box.
    let s = settings(24, Some(64));
    let mut acc = run(None);
    for _ in 0..8 {
        frame(&mut acc, &s);
    }
    let before = gpu().read_f32(acc.node.linear_depth(), 0, 1);
    let mut moved = acc.view;
    let side = (moved.target - moved.eye).cross(DVec3::Y).normalize() * 0.6;
    moved.eye += side;
    moved.target += side;
    acc.view = moved;
    let out = frame(&mut acc, &s);
    assert!(
        acc.node.frames_accumulated() > 1,
        "a small move is not a cut"
    );
    let after = gpu().read_f32(acc.node.linear_depth(), 0, 1);
    let mut fresh = run(Some(moved));
    let fresh_out = frame(&mut fresh, &s);
    // Pixels whose point, moved into the previous camera, lies more than
    // 0.2 m behind what that camera saw there: hidden before (disoccluded).
    let (old_view, new_view) = (run(None).view.view_matrix(), moved.view_matrix());
    let cam = sao_cpu::Frame::new(&acc.camera, W, H);
    let proj = acc.camera.projection_matrix(W, H);
    let mut uncovered = vec![false; after.len()];
    for y in 0..H {
        for x in 0..W {
            let i = (y * W + x) as usize;
            let z = f64::from(after[i]);
            if sao_cpu::is_sky(z) {
                continue;
            }
            let p = cam.position(f64::from(x) + 0.5, f64::from(y) + 0.5, z);
            let world = new_view.inverse() * glam::DVec4::new(p[0], p[1], p[2], 1.0);
            let prev = old_view * world;
            let clip = proj * prev;
            let (u, v) = (clip.x / clip.w, clip.y / clip.w);
            let (px, py) = (
                (u + 1.0) * 0.5 * f64::from(W),
                (1.0 - v) * 0.5 * f64::from(H),
            );
            if px < 0.0 || py < 0.0 || px >= f64::from(W) || py >= f64::from(H) {
                continue;
            }
            let seen = f64::from(before[(py as u32 * W + px as u32) as usize]);
            uncovered[i] = !sao_cpu::is_sky(seen) && seen - prev.z > 0.2;
        }
    }
    let n = uncovered.iter().filter(|&&u| u).count();
    assert!(n > 20, "the move must uncover some floor ({n} px)");
    let d = mean_diff(&out, &fresh_out, &uncovered);
    eprintln!("{n} uncovered px: mean |temporal - fresh| {d:.4}");
    assert!(
        d < 0.03,
        "uncovered pixels differ from a fresh frame by {d}"
    );
    assert!(out.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
}

#[test]
fn history_stays_finite_through_resizes_jumps_and_far_origins() {
    let s = settings(5, Some(16));
    let finite = |v: &[f32]| v.iter().all(|a| a.is_finite() && (0.0..=1.0).contains(a));
    // Resizes between frames: each new size is a new history, reset.
    let scene = sao_scene::procedural::box_on_plane();
    for (w, h) in [(64, 36), (1, 1), (3, 5), (64, 36), (200, 2)] {
        let mut r = SceneRun::of_scene(gpu(), &scene, w, h, false, false).unwrap();
        for _ in 0..3 {
            r.render(gpu(), &s, false).unwrap();
            assert!(finite(&r.visibility(gpu())), "{w}x{h}");
        }
    }
    // Extreme camera jumps and a camera far from the origin moving slowly.
    let mut acc = run(None);
    let base = acc.view;
    for eye in [
        DVec3::new(0.0, 1e6, 5.0),
        DVec3::new(1e-9, 1.0, 1e-9),
        base.eye,
        base.eye + DVec3::X * 1e-7,
    ] {
        acc.view = View { eye, ..base };
        let out = frame(&mut acc, &s);
        assert!(finite(&out), "eye {eye}");
    }
    let far = scene.translated(DVec3::new(1e5, 0.0, -1e5));
    let mut r = SceneRun::of_scene(gpu(), &far, W, H, false, false).unwrap();
    let start = r.view;
    for i in 0..6 {
        let step = DVec3::new(0.01 * f64::from(i), 0.0, 0.0);
        r.view = View {
            eye: start.eye + step,
            target: start.target + step,
            ..start
        };
        r.render(gpu(), &s, false).unwrap();
        assert!(finite(&r.visibility(gpu())), "far origin, frame {i}");
    }
    assert!(
        r.node.frames_accumulated() > 1,
        "slow moves far from the origin keep the history"
    );
}

#[test]
fn composes_with_half_resolution_and_bent_normals() {
    // Accumulation runs at the working resolution, before the blur and the
    // upsample; bent normals are computed per frame beside it.
    let half = |samples, temporal| SaoSettings {
        resolution: sao::Resolution::Half,
        bent_normals: true,
        ..settings(samples, temporal)
    };
    let mut r24 = run(None);
    let s24 = frame(&mut r24, &half(24, None));
    let keep = r24.geometry(gpu());
    let mut r3 = run(None);
    let s3 = frame(&mut r3, &half(3, None));
    let mut acc = run(None);
    let mut out = Vec::new();
    for _ in 0..8 {
        out = frame(&mut acc, &half(3, Some(64)));
    }
    let passes = acc.node.passes();
    assert!(passes.contains(&SaoPass::Upsample));
    assert!(acc.node.bent_normals().is_some());
    assert!(out.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    let (e1, e8) = (mean_diff(&s3, &s24, &keep), mean_diff(&out, &s24, &keep));
    eprintln!("half resolution, mean |A - A(s = 24)|: s = 3 {e1:.4}, 8 frames of s = 3 {e8:.4}");
    assert!(e8 <= 0.01, "8 frames of 3 taps are {e8} from 24 taps");
    assert!(
        e8 < 0.6 * e1,
        "accumulation must reduce the error ({e1} -> {e8})"
    );
}

/// `view` turned about the vertical axis through its target by `degrees`.
fn turned(view: View, degrees: f64) -> View {
    let (sin, cos) = degrees.to_radians().sin_cos();
    let d = view.eye - view.target;
    View {
        eye: view.target + DVec3::new(d.x * cos - d.z * sin, d.y, d.x * sin + d.z * cos),
        ..view
    }
}

#[test]
fn tap_and_blur_changes_keep_the_history_and_still_frames_count_since_the_last_move() {
    let s = settings(3, Some(32));
    let mut acc = run(None);
    for k in 1..=3 {
        frame(&mut acc, &s);
        assert_eq!(
            (acc.node.frames_accumulated(), acc.node.still_frames()),
            (k, k - 1)
        );
    }
    // Other taps, spiral turns and blur: the same integral, the history stays.
    let other = SaoSettings {
        samples: 7,
        spiral_turns: Some(5),
        blur: true,
        blur_radius: 3,
        ..s
    };
    frame(&mut acc, &other);
    assert_eq!(
        (acc.node.frames_accumulated(), acc.node.still_frames()),
        (4, 3)
    );
    // A small turn (not a cut): accumulation goes on, stillness restarts,
    // and the node says so before the frame's prepare.
    let still_view = acc.view.view_matrix();
    assert_eq!(acc.node.still_frames_if(&still_view), 4);
    acc.view = turned(acc.view, 0.5);
    assert_eq!(acc.node.still_frames_if(&acc.view.view_matrix()), 0);
    frame(&mut acc, &other);
    assert_eq!(
        (acc.node.frames_accumulated(), acc.node.still_frames()),
        (5, 0)
    );
    frame(&mut acc, &other);
    assert_eq!(
        (acc.node.frames_accumulated(), acc.node.still_frames()),
        (6, 1)
    );
    // What is estimated changes (the radius): both restart.
    frame(
        &mut acc,
        &SaoSettings {
            radius: 0.8,
            ..other
        },
    );
    assert_eq!(
        (acc.node.frames_accumulated(), acc.node.still_frames()),
        (1, 0)
    );
    // Off: both 0.
    frame(
        &mut acc,
        &SaoSettings {
            temporal: None,
            ..s
        },
    );
    assert_eq!(
        (acc.node.frames_accumulated(), acc.node.still_frames()),
        (0, 0)
    );
}

#[test]
fn taps_spread_over_a_still_views_frames_converge_like_the_full_count() {
    // What `SaoBudget::settings_with_history` hands a 24-tap rung on a still
    // view (tests/budget.rs checks the sequence): ceil(24 / k), at least 3.
    let taps: Vec<u32> = (0..8)
        .map(|still| sao::SaoBudget::spread_samples(24, 32, still))
        .collect();
    assert_eq!(taps, [24, 12, 8, 6, 5, 4, 4, 3]);
    // Against a dense single frame (99 taps), as the convergence test above.
    let mut dense = run(None);
    let reference = frame(&mut dense, &settings(99, None));
    let keep = dense.geometry(gpu());
    let single = |samples| frame(&mut run(None), &settings(samples, None));
    let (s24, s3) = (single(24), single(3));
    let mut acc = run(None);
    let mut out = Vec::new();
    for &n in &taps {
        out = frame(&mut acc, &settings(n, Some(32)));
    }
    assert_eq!(
        acc.node.frames_accumulated(),
        8,
        "a tap change reset the history"
    );
    let (e_spread, e24, e3) = (
        mean_diff(&out, &reference, &keep),
        mean_diff(&s24, &reference, &keep),
        mean_diff(&s3, &reference, &keep),
    );
    eprintln!(
        "mean |A - A(s = 99)|: 8 still frames of {taps:?} taps {e_spread:.4}, one frame of 24 {e24:.4}, of 3 {e3:.4}"
    );
    assert!(
        e_spread <= e24 + 0.002,
        "spread frames ({e_spread}) must be as good as one frame of 24 taps ({e24})"
    );
    assert!(
        e_spread < 0.5 * e3,
        "the history must carry the earlier taps ({e_spread} vs one frame of 3: {e3})"
    );
}

/// Motion vectors (current uv - previous uv, Bevy's convention) of a camera
/// that moved from `previous` to `current` (world-to-view transforms), from
/// the linear depth `z` seen by `current` through `projection`: what an
/// engine's motion prepass writes for a static scene.
fn camera_motion(
    z: &[f32],
    projection: glam::DMat4,
    current: glam::DMat4,
    previous: glam::DMat4,
) -> Vec<[f32; 2]> {
    let to_previous = previous * current.inverse();
    let (w, h) = (W as usize, H as usize);
    (0..w * h)
        .map(|i| {
            let zv = f64::from(z[i]);
            if sao_cpu::is_sky(zv) {
                return [0.0, 0.0];
            }
            let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            let uv = glam::DVec2::new(x / w as f64, y / h as f64);
            let ndc = glam::DVec2::new(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
            // Symmetric perspective: view x = ndc.x (-z) / P[0][0].
            let p = glam::DVec3::new(
                ndc.x * -zv / projection.x_axis.x,
                ndc.y * -zv / projection.y_axis.y,
                zv,
            );
            let clip = projection * (to_previous * p.extend(1.0));
            let prev_ndc = clip.truncate().truncate() / clip.w;
            let prev_uv = glam::DVec2::new((prev_ndc.x + 1.0) * 0.5, (1.0 - prev_ndc.y) * 0.5);
            let m = uv - prev_uv;
            [m.x as f32, m.y as f32]
        })
        .collect()
}

#[test]
fn motion_vectors_reproject_what_the_camera_transform_does_not_say() {
    // The camera slides sideways, but two of the nodes are told it stands
    // still: one gets the motion vectors of the move, one gets nothing. The
    // first must match the node told the truth; the second smears.
    let s = settings(3, Some(32));
    let (mut truthful, mut told, mut blind) = (run(None), run(None), run(None));
    let view0 = truthful.view;
    let still = view0.view_matrix();
    let forward = (view0.target - view0.eye).normalize();
    let right = forward.cross(DVec3::Y).normalize();
    let motion = common::input_texture(wgpu::TextureFormat::Rg32Float, W, H);
    let mut previous = still;
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..8 {
        let shift = right * (0.12 * f64::from(k));
        let view = View {
            eye: view0.eye + shift,
            target: view0.target + shift,
            ..view0
        };
        for r in [&mut truthful, &mut told, &mut blind] {
            r.view = view;
        }
        a = frame(&mut truthful, &s);
        let z = gpu().read_f32(truthful.node.linear_depth(), 0, 1);
        let m = camera_motion(&z, truthful.projection(), view.view_matrix(), previous);
        common::write_texels(&motion, bytemuck::cast_slice(&m), 8);
        let input = sao::MotionInput {
            texture: &motion,
            scale: [1.0, 1.0],
        };
        told.render_with(gpu(), &s, false, still, Some(input))
            .expect("render");
        b = told.visibility(gpu());
        blind
            .render_with(gpu(), &s, false, still, None)
            .expect("render");
        c = blind.visibility(gpu());
        previous = view.view_matrix();
    }
    for r in [&truthful, &told, &blind] {
        assert_eq!(r.node.frames_accumulated(), 8, "no reset on a slide");
    }
    let keep = truthful.geometry(gpu());
    let (told_err, blind_err) = (mean_diff(&b, &a, &keep), mean_diff(&c, &a, &keep));
    eprintln!("mean |A - A(camera told)|: motion vectors {told_err:.5}, neither {blind_err:.5}");
    assert!(
        told_err <= 0.002,
        "motion vectors reproject differently: {told_err}"
    );
    assert!(
        blind_err >= 3.0 * told_err.max(1e-4),
        "the test cannot tell: without motion {blind_err}, with {told_err}"
    );
    // Bad motion inputs are typed errors.
    let small = common::input_texture(wgpu::TextureFormat::Rg32Float, W / 2, H);
    let one_channel = common::input_texture(wgpu::TextureFormat::R32Float, W, H);
    for (texture, scale) in [
        (&small, [1.0, 1.0]),
        (&one_channel, [1.0, 1.0]),
        (&motion, [f32::NAN, 1.0]),
    ] {
        let r = told.render_with(
            gpu(),
            &s,
            false,
            still,
            Some(sao::MotionInput { texture, scale }),
        );
        assert!(
            matches!(r, Err(sao::SaoError::UnsupportedMotion(_))),
            "{r:?}"
        );
        // The refused frame changed nothing the node shows.
        assert_eq!(
            told.visibility(gpu()),
            b,
            "a refused prepare changed the output"
        );
    }
    // The refused input is not kept for later frames: a frame without
    // motion vectors (a rebind to the stand-in) goes on accumulating.
    told.render_with(gpu(), &s, false, still, None)
        .expect("a frame after a refused motion input");
    assert_eq!(told.node.frames_accumulated(), 9);
}
