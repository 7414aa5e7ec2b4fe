//! The hard cases: a generated matrix of named edge cases, each run on the GPU
//! and checked against invariants (see the README's "Hard cases" table).
//! `cargo test --test hard_cases -- --list` names every case; a filter runs some.
//!
//! Tolerances, each with its reason:
//! - range: every output finite and in [0, 1]; sky exactly 1 (no tolerance).
//! - plane: visibility >= 0.98 on a plane seen at up to 85 degrees.
//! - edge leak: a box floating 2r above a plane has nothing within r of any
//!   visible point, so its true visibility is 1: 1 - min(A) <= 0.02.
//! - cpu: GPU against the f64 reference run on the GPU's own linear depth,
//!   after blur: 2e-3 per pixel, with at most 1% of pixels allowed up to 2/s
//!   (float rounding flips a tap's pixel or a normal's side).
//! - scale: the same scene scaled by k with r scaled by k: within 2e-3 of k = 1.
//! - translation: the scene and camera moved 1e5 units: within 0.01 per pixel
//!   for Depth32Float (the prepass renders relative to the scene origin in f64).
//! - continuity: stepping near or far by 1% changes mean visibility by < 5e-3.
//! - accuracy: RMSE against the ray-traced truth (256 rays, reference falloff,
//!   geometry pixels) at most a bound read off the calibrated runs, on an
//!   inside corner (analytic, see tests/truth.rs), a crease, a thin panel and
//!   a fence; where the calibration matters the authors' constants exceed the
//!   same bound (checked too, so the bound can fail); and the thickness
//!   setting against the CPU reference.

mod common;

use common::gpu;
use glam::{DVec3, Vec3};
use libtest_mimic::{Arguments, Failed, Trial};
use sao::{DepthConvention, Projection, SaoCamera, SaoSettings};
use sao_scene::gpu::GpuScene;
use sao_scene::prepass::Prepass;
use sao_scene::{Scene, View, procedural};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

const D16: wgpu::TextureFormat = wgpu::TextureFormat::Depth16Unorm;
const D24: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;
const D32: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

fn fmt_name(f: wgpu::TextureFormat) -> &'static str {
    match f {
        D16 => "d16",
        D24 => "d24",
        _ => "d32",
    }
}

/// (depth format, reversed-Z, normal prepass).
type StationKey = (wgpu::TextureFormat, bool, bool);

/// One prepass + node per [`StationKey`], shared by every case.
struct Runner {
    stations: Mutex<HashMap<StationKey, (Prepass, sao::SaoNode)>>,
}

/// What one case rendered.
struct Out {
    w: u32,
    h: u32,
    ao: Vec<[f32; 2]>,
    z: Vec<f32>,
    camera: SaoCamera,
    settings: SaoSettings,
    storage: sao_cpu::DepthStorage,
    /// The prepass normals when the node read them.
    normals: Option<Vec<[f64; 3]>>,
}

impl Out {
    fn sky(&self, i: usize) -> bool {
        sao_cpu::is_sky(f64::from(self.z[i]))
    }
    fn geometry_min(&self) -> f32 {
        (0..self.ao.len())
            .filter(|&i| !self.sky(i))
            .map(|i| self.ao[i][0])
            .fold(1.0, f32::min)
    }
    fn covered(&self) -> usize {
        (0..self.ao.len()).filter(|&i| !self.sky(i)).count()
    }
}

impl Runner {
    #[allow(clippy::too_many_arguments)]
    fn render(
        &self,
        scene: &Scene,
        view: &View,
        camera: SaoCamera,
        format: wgpu::TextureFormat,
        (w, h): (u32, u32),
        settings: SaoSettings,
        normals: bool,
    ) -> Result<Out, Failed> {
        let g = gpu();
        let reversed = camera.depth == DepthConvention::ReversedZ;
        let mut stations = self.stations.lock().unwrap_or_else(|e| e.into_inner());
        let (prepass, node) = stations
            .entry((format, reversed, normals))
            .or_insert_with(|| {
                (
                    Prepass::new(&g.device, format, normals, reversed),
                    sao::SaoNode::new(&g.device, &Default::default()).unwrap(),
                )
            });
        let targets = prepass.targets(&g.device, w, h);
        let gpu_scene = GpuScene::new(&g.device, scene).expect("fits");
        let inputs = sao::SaoInputs {
            depth: &targets.depth,
            normals: targets.normals.as_ref().map(|texture| sao::NormalInput {
                texture,
                encoding: sao::NormalEncoding::Signed,
                space: sao::NormalSpace::View,
            }),
            second_layer: None,
        };
        node.prepare(&g.device, &g.queue, &inputs, &camera, &settings)
            .map_err(|e| format!("prepare: {e}"))?;
        let mut encoder = g.device.create_command_encoder(&Default::default());
        prepass.encode(
            &g.queue,
            &mut encoder,
            &gpu_scene,
            &targets,
            view,
            camera.projection_matrix(w, h),
            &[],
        );
        node.encode(&mut encoder);
        g.queue.submit([encoder.finish()]);
        let z = g.read_f32(node.linear_depth(), 0, 1);
        let visibility = g.read_f32(node.output_texture(), 0, 1);
        let ao = common::keys(&visibility, &z, &camera, &settings, (w, h));
        let normals = targets.normals.as_ref().map(|t| {
            g.read_f16(t, 0, 4)
                .chunks_exact(4)
                .map(|n| [n[0], n[1], n[2]].map(f64::from))
                .collect()
        });
        let storage = match format {
            D16 => sao_cpu::DepthStorage::Unorm16,
            D24 => sao_cpu::DepthStorage::Unorm24,
            _ => sao_cpu::DepthStorage::Float32,
        };
        Ok(Out {
            w,
            h,
            ao,
            z,
            camera,
            settings,
            storage,
            normals,
        })
    }
}

fn check_range(o: &Out) -> Result<(), Failed> {
    for (i, a) in o.ao.iter().enumerate() {
        if !(a[0].is_finite() && (0.0..=1.0).contains(&a[0])) {
            return Err(format!("pixel {i}: A = {}", a[0]).into());
        }
        if o.sky(i) && a[0] != 1.0 {
            return Err(format!("sky pixel {i} has A = {}", a[0]).into());
        }
    }
    if o.z.iter().any(|z| !z.is_finite() || *z > 0.0) {
        return Err("linear depth not finite or positive".into());
    }
    Ok(())
}

/// Some geometry pixel must be darker than `bound` (the effect still works).
fn check_max_min(o: &Out, bound: f32, what: &str) -> Result<(), Failed> {
    let min = o.geometry_min();
    if min >= bound {
        Err(format!("{what}: darkest pixel {min} >= {bound}: occlusion lost").into())
    } else {
        Ok(())
    }
}

fn check_min(o: &Out, bound: f32, what: &str) -> Result<(), Failed> {
    let min = o.geometry_min();
    if min < bound {
        Err(format!(
            "{what}: min visibility {min} < {bound} ({} px covered)",
            o.covered()
        )
        .into())
    } else {
        Ok(())
    }
}

/// GPU output against the CPU reference run on the GPU's own linear depth.
fn check_cpu(o: &Out) -> Result<(), Failed> {
    let frame = sao_cpu::Frame::new(&o.camera, o.w, o.h).with_storage(o.storage);
    let z0 = sao_cpu::Image {
        width: o.w,
        height: o.h,
        data: o.z.iter().map(|&v| f64::from(v)).collect(),
    };
    let levels = sao_cpu::pyramid(z0, frame.max_mip(&o.settings));
    let (raw, key) = sao_cpu::sample(&frame, &o.settings, &levels, o.normals.as_deref());
    let s = &o.settings;
    let cpu = if s.blur {
        sao_cpu::blur(s, &sao_cpu::blur(s, &raw, &key, 0), &key, 1)
    } else {
        raw
    };
    let gpu: Vec<f64> = o.ao.iter().map(|a| f64::from(a[0])).collect();
    within_flips(&cpu.data, &gpu, s.samples, "vs CPU")
}

/// Per pixel within 2e-3, except at most 1% of pixels (discrete flips: a tap's
/// pixel or a normal's side) by at most 2/s.
fn within_flips(a: &[f64], b: &[f64], samples: u32, what: &str) -> Result<(), Failed> {
    let (mut over, mut max) = (0usize, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        let d = (x - y).abs();
        max = max.max(d);
        over += usize::from(d > 2e-3);
    }
    let flip = 2.0 / f64::from(samples);
    if over * 100 > a.len().max(100) || max > flip.max(2e-3) {
        return Err(format!("{what}: max {max:.3e}, {over} of {} px over 2e-3", a.len()).into());
    }
    Ok(())
}

/// Case-name part for the normal source.
fn nsrc(normals: bool) -> &'static str {
    if normals { "nbuf" } else { "ndepth" }
}

fn plane_view(angle_deg: f64, distance: f64, near: f64, far: f64) -> View {
    let a = angle_deg.to_radians();
    View {
        eye: DVec3::new(0.0, distance * a.cos(), distance * a.sin()),
        target: DVec3::ZERO,
        fov_y: 1.0,
        near,
        far,
    }
}

fn camera_for(kind: &str, view: &View, ortho_height: f64) -> SaoCamera {
    use DepthConvention::*;
    let (n, f) = (view.near, view.far);
    match kind {
        "persp" => SaoCamera::perspective(view.fov_y, n, f, Standard),
        "persp_rev" => SaoCamera::perspective(view.fov_y, n, f, ReversedZ),
        "persp_inf" => SaoCamera::perspective(view.fov_y, n, f64::INFINITY, Standard),
        "persp_rev_inf" => SaoCamera::perspective(view.fov_y, n, f64::INFINITY, ReversedZ),
        _ => SaoCamera {
            projection: Projection::Orthographic {
                height: ortho_height,
            },
            near: n,
            far: f,
            depth: ReversedZ,
        },
    }
}

type Check = Box<dyn Fn(&Runner) -> Result<(), Failed> + Send + Sync>;

/// (scene, RMSE bound against the truth for the calibrated defaults, whether
/// the authors' constants must exceed it). Bounds: the calibrated RMSE
/// measured by this suite at 160x90 plus 0.01 (2026-12-15, lavapipe:
/// inside_corner 0.0282, crease 0.0314, thin_wall 0.0196, fence 0.0177; the
/// authors' constants 0.1330, 0.0843, 0.0871, 0.0559).
const ACCURACY_BOUNDS: [(&str, f64, bool); 4] = [
    ("inside_corner", 0.04, true),
    ("crease", 0.04, true),
    ("thin_wall", 0.03, true),
    ("fence", 0.03, true),
];

/// RMSE of the node against the traced truth on `name` at 160x90.
fn truth_rmse(r: &Runner, name: &str, settings: SaoSettings) -> Result<f64, Failed> {
    let scene = procedural::by_name(name).map_err(|e| e.to_string())?;
    let (w, h) = (160, 90);
    let camera = SaoCamera::perspective(
        scene.view.fov_y,
        scene.view.near,
        scene.view.far,
        DepthConvention::ReversedZ,
    );
    let settings = SaoSettings {
        radius: scene.ao_radius,
        ..settings
    };
    let o = r.render(&scene, &scene.view, camera, D32, (w, h), settings, false)?;
    check_range(&o)?;
    let truth = sao_truth::RayTracer::new(&scene).visibility_image(
        &scene.view,
        &camera,
        w,
        h,
        scene.ao_radius,
        256,
        sao_truth::Falloff::Reference,
    );
    let vis: Vec<f32> = o.ao.iter().map(|a| a[0]).collect();
    let geometry: Vec<bool> = (0..vis.len()).map(|i| !o.sky(i)).collect();
    let e = sao_truth::metrics::errors(&vis, &truth, &geometry);
    eprintln!(
        "{name}: RMSE vs truth {:.4}, bias {:+.4} (intensity {}, contrast {})",
        e.rmse, e.bias, settings.intensity, settings.contrast
    );
    Ok(e.rmse)
}

fn cases() -> Vec<(String, Check)> {
    let mut out: Vec<(String, Check)> = Vec::new();
    let formats = [D16, D24, D32];

    // Accuracy against the ray tracer, with the calibrated and the authors' constants.
    for (name, bound, authors_fail) in ACCURACY_BOUNDS {
        out.push((
            format!("accuracy::{name}/calibrated"),
            Box::new(move |r: &Runner| {
                let e = truth_rmse(r, name, SaoSettings::default())?;
                if e > bound {
                    return Err(format!("RMSE vs truth {e:.4} > {bound}").into());
                }
                Ok(())
            }),
        ));
        if authors_fail {
            out.push((
                format!("accuracy::{name}/authors_exceed_the_bound"),
                Box::new(move |r: &Runner| {
                    let e = truth_rmse(r, name, SaoSettings::preset(sao::Quality::Authors))?;
                    if e <= bound {
                        return Err(format!(
                            "the authors' constants meet the bound ({e:.4} <= {bound}): it tests nothing"
                        )
                        .into());
                    }
                    Ok(())
                }),
            ));
        }
        for t in [0.05f32, 0.2, 1.0] {
            out.push((
                format!("accuracy::{name}/thickness_{t}/vs_cpu"),
                Box::new(move |r: &Runner| {
                    let scene = procedural::by_name(name).map_err(|e| e.to_string())?;
                    let v = scene.view;
                    let camera =
                        SaoCamera::perspective(v.fov_y, v.near, v.far, DepthConvention::ReversedZ);
                    let settings = SaoSettings {
                        radius: scene.ao_radius,
                        thickness: Some(t),
                        ..Default::default()
                    };
                    let o = r.render(&scene, &v, camera, D32, (64, 48), settings, false)?;
                    check_range(&o)?;
                    check_cpu(&o)
                }),
            ));
        }
    }

    // Projection x near x far x depth format, a plane at 45 degrees.
    for kind in ["persp", "persp_rev", "persp_inf", "persp_rev_inf", "ortho"] {
        for near in [1e-4, 1e-2, 1.0, 10.0] {
            let fars: Vec<f64> = if kind.ends_with("inf") {
                vec![f64::INFINITY]
            } else {
                vec![near * 1.001, 100.0, 1e4, 1e7]
            };
            for far in fars {
                if far <= near {
                    continue;
                }
                for format in formats {
                    for normals in [false, true] {
                        let name = format!(
                            "projection::{kind}/near_{near:e}/far_{far:e}/{}/{}",
                            fmt_name(format),
                            nsrc(normals)
                        );
                        out.push((
                            name,
                            Box::new(move |r: &Runner| {
                                let d = (4.0 * near).max(4.0);
                                let view = plane_view(
                                    45.0,
                                    d,
                                    near,
                                    if far.is_finite() { far } else { 1e30 },
                                );
                                let cam = camera_for(kind, &view, d);
                                let s = SaoSettings {
                                    radius: (d / 4.0) as f32,
                                    ..Default::default()
                                };
                                let o = r.render(
                                    &procedural::plane(),
                                    &view,
                                    cam,
                                    format,
                                    (64, 48),
                                    s,
                                    normals,
                                )?;
                                check_range(&o)?;
                                check_min(&o, 0.98, "plane at 45 degrees")?;
                                check_cpu(&o)
                            }),
                        ));
                    }
                }
            }
        }
    }

    // The same cameras on a box on a plane: where the depth buffer can resolve
    // the radius, the contact shadow must survive the precision-aware bias.
    for kind in ["persp", "persp_rev", "persp_inf", "persp_rev_inf", "ortho"] {
        for near in [1e-4, 1e-2, 1.0] {
            let fars: Vec<f64> = if kind.ends_with("inf") {
                vec![f64::INFINITY]
            } else {
                vec![100.0, 1e4, 1e7]
            };
            for far in fars {
                for format in formats {
                    let name = format!(
                        "contact::{kind}/near_{near:e}/far_{far:e}/{}",
                        fmt_name(format)
                    );
                    out.push((
                        name,
                        Box::new(move |r: &Runner| {
                            let scene = procedural::box_on_plane();
                            let view = View {
                                near,
                                far: if far.is_finite() { far } else { 1e30 },
                                ..scene.view
                            };
                            let cam = camera_for(kind, &view, 4.0);
                            let s = SaoSettings {
                                radius: 0.5,
                                ..Default::default()
                            };
                            let o = r.render(&scene, &view, cam, format, (128, 96), s, false)?;
                            check_range(&o)?;
                            check_cpu(&o)?;
                            // The precision bias at the box's distance (about 4.7 m), in units of r.
                            let frame = sao_cpu::Frame::new(&cam, 128, 96).with_storage(o.storage);
                            let z = -4.7;
                            let dz = frame.depth_error(z);
                            let footprint = if kind == "ortho" {
                                1.0 / frame.proj_scale
                            } else {
                                -z / frame.proj_scale
                            };
                            let precision = 2.0 * dz / 0.5 + 2.0 * dz / footprint;
                            if precision < 0.05 {
                                check_max_min(&o, 0.8, "contact shadow")
                            } else {
                                Ok(())
                            }
                        }),
                    ));
                }
            }
        }
    }

    // Resolutions, including the adapter's largest side.
    let max = gpu().device.limits().max_texture_dimension_2d;
    for (w, h) in [
        (1, 1),
        (2, 2),
        (3, 5),
        (7, 1),
        (1, 7),
        (1023, 767),
        (4096, 4),
        (max, 1),
        (1, max),
    ] {
        for format in formats {
            for depth in [DepthConvention::Standard, DepthConvention::ReversedZ] {
                let name = format!("resolution::{w}x{h}/{}/{depth:?}", fmt_name(format));
                out.push((
                    name,
                    Box::new(move |r: &Runner| {
                        let scene = procedural::box_on_plane();
                        let v = scene.view;
                        let cam = SaoCamera::perspective(v.fov_y, v.near, v.far, depth);
                        let o = r.render(
                            &scene,
                            &v,
                            cam,
                            format,
                            (w, h),
                            SaoSettings {
                                radius: 0.5,
                                ..Default::default()
                            },
                            false,
                        )?;
                        check_range(&o)?;
                        if w * h <= 64 * 64 {
                            check_cpu(&o)
                        } else {
                            Ok(())
                        }
                    }),
                ));
            }
        }
    }

    // Half and quarter resolution (with and without bent normals) at the same
    // awkward sizes: odd sides, sides too small for the level, the largest side.
    for (w, h) in [
        (1, 1),
        (2, 2),
        (3, 5),
        (7, 1),
        (5, 5),
        (17, 9),
        (1023, 767),
        (4096, 4),
        (max, 1),
    ] {
        for resolution in [sao::Resolution::Half, sao::Resolution::Quarter] {
            for format in [D16, D32] {
                for bent_normals in [false, true] {
                    let name = format!(
                        "reduced::{w}x{h}/{resolution:?}/{}{}",
                        fmt_name(format),
                        if bent_normals { "/bent" } else { "" }
                    );
                    out.push((
                        name,
                        Box::new(move |r: &Runner| {
                            let scene = procedural::box_on_plane();
                            let v = scene.view;
                            let depth = DepthConvention::ReversedZ;
                            let cam = SaoCamera::perspective(v.fov_y, v.near, v.far, depth);
                            let settings = SaoSettings {
                                radius: 0.5,
                                resolution,
                                bent_normals,
                                ..Default::default()
                            };
                            let o = r.render(&scene, &v, cam, format, (w, h), settings, false)?;
                            check_range(&o)
                        }),
                    ));
                }
            }
        }
    }

    // Radius x sample count, the box-on-plane scene scaled with the radius.
    for radius in [1e-6f64, 1e-3, 1.0, 1e3, 1e6] {
        for samples in [1u32, 2, 3, 11, 99] {
            for depth in [DepthConvention::Standard, DepthConvention::ReversedZ] {
                let name = format!("radius::{radius:e}/s_{samples}/{depth:?}");
                out.push((
                    name,
                    Box::new(move |r: &Runner| {
                        let run = |k: f64| {
                            let scene = scaled_box_on_plane(k);
                            let v = scene.view;
                            let cam = SaoCamera::perspective(v.fov_y, v.near, v.far, depth);
                            let s = SaoSettings {
                                radius: (0.5 * k) as f32,
                                samples,
                                ..Default::default()
                            };
                            r.render(&scene, &v, cam, D32, (64, 48), s, false)
                        };
                        let o = run(radius)?;
                        check_range(&o)?;
                        check_cpu(&o)?;
                        let unit = run(1.0)?;
                        let vis =
                            |o: &Out| o.ao.iter().map(|a| f64::from(a[0])).collect::<Vec<_>>();
                        within_flips(
                            &vis(&o),
                            &vis(&unit),
                            samples,
                            &format!("scale {radius:e} vs scale 1"),
                        )
                    }),
                ));
            }
        }
    }

    // A plane from 0 to 89.9 degrees.
    for angle in [0.0, 15.0, 30.0, 45.0, 60.0, 70.0, 75.0, 80.0, 85.0, 89.9] {
        for kind in ["persp", "persp_rev", "ortho"] {
            for format in formats {
                for normals in [false, true] {
                    let name = format!(
                        "plane::{angle}deg/{kind}/{}/{}",
                        fmt_name(format),
                        nsrc(normals)
                    );
                    out.push((
                        name,
                        Box::new(move |r: &Runner| {
                            let view = plane_view(angle, 4.0, 0.05, 5000.0);
                            let cam = camera_for(kind, &view, 4.0);
                            let o = r.render(
                                &procedural::plane(),
                                &view,
                                cam,
                                format,
                                (96, 72),
                                SaoSettings::default(),
                                normals,
                            )?;
                            check_range(&o)?;
                            if angle <= 85.0 {
                                check_min(&o, 0.98, "plane")
                            } else {
                                Ok(())
                            }
                        }),
                    ));
                }
            }
        }
    }

    // Geometry families.
    for geometry in [
        "all_sky",
        "one_pixel",
        "sliver",
        "floating_box",
        "translated_1e5",
        "inside_box",
    ] {
        for format in formats {
            for depth in [DepthConvention::Standard, DepthConvention::ReversedZ] {
                for normals in [false, true] {
                    let name = format!(
                        "geometry::{geometry}/{}/{depth:?}/{}",
                        fmt_name(format),
                        nsrc(normals)
                    );
                    out.push((
                        name,
                        Box::new(move |r: &Runner| {
                            geometry_case(r, geometry, format, depth, normals)
                        }),
                    ));
                }
            }
        }
    }

    // Continuity: small steps of near or far.
    for param in ["near", "far"] {
        for format in formats {
            let name = format!("continuity::{param}/{}", fmt_name(format));
            out.push((
                name,
                Box::new(move |r: &Runner| {
                    let scene = procedural::box_on_plane();
                    let mut means = Vec::new();
                    for k in 0..8 {
                        let mut v = scene.view;
                        let step = 1.01f64.powi(k);
                        if param == "near" {
                            v.near *= step
                        } else {
                            v.far = 20.0 * step
                        }
                        let cam = SaoCamera::perspective(
                            v.fov_y,
                            v.near,
                            v.far,
                            DepthConvention::ReversedZ,
                        );
                        let o = r.render(
                            &scene,
                            &v,
                            cam,
                            format,
                            (96, 72),
                            SaoSettings {
                                radius: 0.5,
                                ..Default::default()
                            },
                            false,
                        )?;
                        check_range(&o)?;
                        means.push(
                            o.ao.iter().map(|a| f64::from(a[0])).sum::<f64>() / o.ao.len() as f64,
                        );
                    }
                    let worst = means
                        .windows(2)
                        .map(|p| (p[1] - p[0]).abs())
                        .fold(0.0, f64::max);
                    if worst >= 5e-3 {
                        Err(
                            format!("mean visibility jumps by {worst} for a 1% step: {means:?}")
                                .into(),
                        )
                    } else {
                        Ok(())
                    }
                }),
            ));
        }
    }
    out
}

/// box_on_plane with every length multiplied by k (camera planes too).
fn scaled_box_on_plane(k: f64) -> Scene {
    let kf = k as f32;
    let view = View {
        eye: DVec3::new(2.2, 2.4, 3.4) * k,
        target: DVec3::new(0.0, 0.3, 0.0) * k,
        fov_y: 1.0,
        near: 0.05 * k,
        far: 200.0 * k,
    };
    let mut s = procedural::boxes(
        "scaled box",
        Some(100.0 * kf),
        &[(
            Vec3::new(-0.5, 0.0, -0.5) * kf,
            Vec3::new(0.5, 1.0, 0.5) * kf,
        )],
        view,
    );
    s.ao_radius = 0.5 * kf;
    s
}

fn geometry_case(
    r: &Runner,
    geometry: &str,
    format: wgpu::TextureFormat,
    depth: DepthConvention,
    normals: bool,
) -> Result<(), Failed> {
    let view = |eye: DVec3, target: DVec3| View {
        eye,
        target,
        fov_y: 1.0,
        near: 0.05,
        far: 500.0,
    };
    let s = SaoSettings {
        radius: 0.5,
        ..Default::default()
    };
    let render = |scene: &Scene, v: View| {
        let cam = SaoCamera::perspective(v.fov_y, v.near, v.far, depth);
        r.render(scene, &v, cam, format, (96, 72), s, normals)
    };
    match geometry {
        "all_sky" => {
            // A box behind the camera: nothing in view.
            let v = view(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0));
            let scene = procedural::boxes(
                "behind",
                None,
                &[(Vec3::new(-1.0, -1.0, 2.0), Vec3::new(1.0, 1.0, 3.0))],
                v,
            );
            let o = render(&scene, v)?;
            check_range(&o)?;
            if o.covered() != 0 {
                return Err(format!("{} px covered", o.covered()).into());
            }
            Ok(())
        }
        "one_pixel" => {
            let v = view(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0));
            // 0.8 px wide at 40 m (a pixel is 0.607 m there), centred on the
            // pixel centre just up-right of the image centre: exactly one pixel.
            let (c, h) = (0.5 * 0.607, 0.4 * 0.607);
            let scene = procedural::boxes(
                "speck",
                None,
                &[(
                    Vec3::new(c - h, c - h, -40.0 - h),
                    Vec3::new(c + h, c + h, -40.0 + h),
                )],
                v,
            );
            let o = render(&scene, v)?;
            check_range(&o)?;
            if o.covered() != 1 {
                return Err(format!("{} px covered, wanted exactly 1", o.covered()).into());
            }
            check_min(&o, 0.98, "a lone speck")
        }
        "sliver" => {
            // A wall 1 px wide seen edge-on in front of the sky, far from everything.
            let v = view(DVec3::new(0.0, 0.0, 10.0), DVec3::ZERO);
            // 0.8 px wide at 10 m (a pixel is 0.152 m there), centred on the
            // column of pixel centres just right of the image centre.
            let (c, h) = (0.5 * 0.152, 0.4 * 0.152);
            let scene = procedural::boxes(
                "sliver",
                None,
                &[(Vec3::new(c - h, -3.0, -0.5), Vec3::new(c + h, 3.0, 0.5))],
                v,
            );
            let o = render(&scene, v)?;
            check_range(&o)?;
            let columns: std::collections::BTreeSet<usize> = (0..o.ao.len())
                .filter(|&i| !o.sky(i))
                .map(|i| i % o.w as usize)
                .collect();
            if columns.len() != 1 {
                return Err(format!("the sliver covers columns {columns:?}, wanted one").into());
            }
            check_min(&o, 0.98, "a convex sliver")
        }
        "floating_box" => {
            // Nothing within r of any visible point: any darkening is a leak at a
            // silhouette (against the ground behind it or the sky).
            let v = view(DVec3::new(2.5, 2.0, 4.0), DVec3::new(0.0, 1.4, 0.0));
            let scene = procedural::boxes(
                "floating",
                Some(100.0),
                &[(Vec3::new(-0.5, 1.0, -0.5), Vec3::new(0.5, 2.0, 0.5))],
                v,
            );
            let o = render(&scene, v)?;
            check_range(&o)?;
            check_min(&o, 0.98, "edge leak")
        }
        "translated_1e5" => {
            let scene = procedural::box_on_plane();
            let here = render(&scene, scene.view)?;
            let moved = scene.translated(DVec3::splat(1e5));
            let there = render(&moved, moved.view)?;
            check_range(&there)?;
            let worst = here
                .ao
                .iter()
                .zip(&there.ao)
                .map(|(a, b)| (a[0] - b[0]).abs())
                .fold(0.0, f32::max);
            if format == D32 && worst > 0.01 {
                return Err(format!("moving 1e5 changed AO by {worst}").into());
            }
            // Depth16/24 quantize depth, not position: the same bound holds there too.
            if worst > 0.01 {
                return Err(
                    format!("moving 1e5 changed AO by {worst} ({})", fmt_name(format)).into(),
                );
            }
            Ok(())
        }
        "inside_box" => {
            // The camera inside a closed box: every pixel is an inner face.
            let v = view(DVec3::ZERO, DVec3::new(1.0, -0.3, -1.0));
            let scene =
                procedural::boxes("room", None, &[(Vec3::splat(-2.0), Vec3::splat(2.0))], v);
            let o = render(&scene, v)?;
            check_range(&o)?;
            if o.covered() != o.ao.len() {
                return Err("inside a box every pixel is geometry".into());
            }
            Ok(())
        }
        other => Err(format!("unknown geometry {other}").into()),
    }
}

fn main() {
    let args = Arguments::from_args();
    let runner = Arc::new(Runner {
        stations: Mutex::new(HashMap::new()),
    });
    let trials: Vec<Trial> = cases()
        .into_iter()
        .map(|(name, check)| {
            let r = runner.clone();
            Trial::test(name, move || check(&r))
        })
        .collect();
    assert!(trials.len() >= 500, "the matrix has {} cases", trials.len());
    libtest_mimic::run(&args, trials).exit();
}
