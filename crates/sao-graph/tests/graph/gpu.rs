//! The graph on a real device (lavapipe in CI): a procedural scene through
//! the effects graph at 128x96. Checks culling (no SAO without AO, no bent
//! normals without environment lighting), outputs finite, environment
//! lighting darker at the box/plane contact than in the open, timings, and
//! that the graph's slots really share textures.

use crate::common;

use common::{camera, gpu, read_bytes, read_floats};
use glam::DVec3;
use sao_graph::names::{AO, BENT_NORMALS, LIT, NORMALS};
use sao_graph::nodes::SaoEffect;
use sao_graph::{
    EffectsConfig, EncodeContext, FinalView, FrameInputs, Graph, GraphOptions, Node, NodeIo,
    TextureDesc, build, sao_settings,
};
use sao_scene::effects::{AoEffect, Effects};
use sao_scene::gpu::GpuScene;

const W: u32 = 128;
const H: u32 = 96;

struct Rendered {
    graph: Graph,
    scene: sao_scene::Scene,
}

fn render(scene_name: &str, effects: Effects, view: FinalView) -> Rendered {
    render_layers(scene_name, effects, view, false)
}

fn render_layers(
    scene_name: &str,
    effects: Effects,
    view: FinalView,
    second_layer: bool,
) -> Rendered {
    let g = gpu();
    let scene = sao_scene::procedural::by_name(scene_name).unwrap();
    let config = EffectsConfig {
        view,
        second_layer,
        ..EffectsConfig::new(effects).timestamps_if_supported(&g.device)
    };
    let mut graph = build(&g.device, &g.queue, &config).unwrap();
    let gpu_scene = GpuScene::new(&g.device, &scene).expect("fits");
    let frame = FrameInputs {
        scene: &gpu_scene,
        view: scene.view,
        camera: camera(&scene.view),
        width: W,
        height: H,
        visible: &[],
        sao: sao_settings(&effects, Default::default()),
    };
    graph.prepare(&g.device, &g.queue, &frame).unwrap();
    let mut encoder = g.device.create_command_encoder(&Default::default());
    graph.encode(&g.device, &g.queue, &mut encoder, &frame);
    g.queue.submit([encoder.finish()]);
    Rendered { graph, scene }
}

fn texture<'a>(r: &'a Rendered, name: &str) -> &'a wgpu::Texture {
    r.graph
        .resource(name)
        .and_then(|r| r.texture.as_ref())
        .unwrap_or_else(|| panic!("{name} not in the graph"))
}

fn luminance(rgba: &[u8]) -> Vec<f32> {
    rgba.chunks_exact(4)
        .map(|p| 0.2126 * f32::from(p[0]) + 0.7152 * f32::from(p[1]) + 0.0722 * f32::from(p[2]))
        .collect()
}

fn sao_passes(r: &Rendered) -> usize {
    r.graph
        .recorded()
        .iter()
        .filter(|p| p.node == "sao")
        .count()
}

#[test]
fn environment_lighting_is_darker_at_the_contact_than_in_the_open() {
    let scene = sao_scene::procedural::by_name("box_on_plane").unwrap();
    let effects = Effects::for_procedural("box_on_plane", &scene);
    assert!(effects.ao.unwrap().bent_normals && effects.environment.is_some());
    let with = render("box_on_plane", effects, FinalView::Shaded);
    let without_ao = render(
        "box_on_plane",
        Effects {
            ao: None,
            ..effects
        },
        FinalView::Shaded,
    );
    assert_eq!(with.graph.plan().output, LIT);
    assert!(with.graph.running().contains(&"environment lighting"));
    assert!(
        with.graph.culled().contains(&"shading"),
        "one composite only"
    );
    assert!(sao_passes(&with) >= 2, "{:?}", with.graph.recorded());
    let sao = with.graph.node::<SaoEffect>().unwrap();
    assert!(sao.computes_bent_normals());
    let bent_tex = texture(&with, BENT_NORMALS);
    assert_eq!(bent_tex.format(), wgpu::TextureFormat::Rgba16Float);

    let g = gpu();
    let ao_tex = texture(&with, AO);
    assert_eq!(ao_tex.format(), wgpu::TextureFormat::R32Float);
    let ao: Vec<f32> = read_floats(g, ao_tex);
    let normals = read_floats(g, texture(&with, NORMALS));
    let bent = read_floats(g, bent_tex);
    assert!(ao.iter().all(|a| a.is_finite() && (0.0..=1.0).contains(a)));
    assert!(normals.iter().chain(&bent).all(|v| v.is_finite()));
    for b in bent.chunks_exact(4).filter(|b| b[3] > 0.5) {
        let len = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        assert!((len - 1.0).abs() < 0.02, "bent normal length {len}");
    }
    let lit = luminance(&read_bytes(g, texture(&with, LIT)));
    let lit_no_ao = luminance(&read_bytes(g, texture(&without_ao, LIT)));

    // Ground pixels (world normal up, below the box top), split by visibility.
    let to_world = with.scene.view.view_matrix().inverse();
    let (mut dark, mut open) = (Vec::new(), Vec::new());
    for (i, n) in normals.chunks_exact(4).enumerate() {
        if n[3] < 0.5 {
            continue;
        }
        let world = to_world.transform_vector3(DVec3::new(n[0].into(), n[1].into(), n[2].into()));
        if world.y < 0.95 {
            continue;
        }
        // With the calibrated constants the contact is lighter than with the
        // authors' (closer to the ray-traced truth): 0.8 still means occluded.
        if ao[i] < 0.8 {
            dark.push(i);
        } else if ao[i] > 0.98 {
            open.push(i);
        }
    }
    assert!(
        dark.len() >= 10 && open.len() >= 10,
        "dark {} open {}",
        dark.len(),
        open.len()
    );
    let mean =
        |px: &[usize], img: &[f32]| px.iter().map(|&i| img[i]).sum::<f32>() / px.len() as f32;
    let (d, o) = (mean(&dark, &lit), mean(&open, &lit));
    // (0.89 with the calibrated constants, 0.8 was the authors' look.)
    assert!(d < 0.95 * o, "contact {d} vs open {o} (of 255)");
    // Without AO the same ground pixels are lit alike, and brighter at the contact.
    let (d0, o0) = (mean(&dark, &lit_no_ao), mean(&open, &lit_no_ao));
    assert!(
        (d0 - o0).abs() < 0.1 * o0,
        "no AO: contact {d0} vs open {o0}"
    );
    assert!(d < d0 - 5.0, "AO darkens the contact: {d} vs {d0}");
}

#[test]
fn a_scene_without_ao_records_no_sao_node() {
    let r = render("box_on_plane", Effects::none(), FinalView::Shaded);
    assert!(!r.graph.running().contains(&"sao"));
    assert!(r.graph.culled().contains(&"sao"));
    assert_eq!(sao_passes(&r), 0, "{:?}", r.graph.recorded());
    let sao = r.graph.node::<SaoEffect>().unwrap();
    assert!(sao.sao().passes().is_empty(), "never prepared");
    assert!(r.graph.resource(AO).is_none());
    let names: Vec<_> = r.graph.recorded().iter().map(|p| p.node).collect();
    assert_eq!(names, ["depth prepass", "shading"]);
}

#[test]
fn without_environment_lighting_no_bent_normals_are_asked_for() {
    let scene = sao_scene::procedural::by_name("box_on_plane").unwrap();
    // The scene asks for bent normals, but nothing that runs reads them.
    let effects = Effects {
        ao: Some(AoEffect {
            radius: scene.ao_radius,
            bent_normals: true,
        }),
        environment: None,
    };
    let r = render("box_on_plane", effects, FinalView::Shaded);
    assert!(r.graph.running().contains(&"sao"));
    assert!(!r.graph.plan().is_live(BENT_NORMALS));
    let sao = r.graph.node::<SaoEffect>().unwrap();
    assert!(!sao.computes_bent_normals());
    assert!(
        sao.sao().bent_normals().is_none(),
        "no bent-normal texture allocated"
    );
    assert!(r.graph.resource(BENT_NORMALS).is_none());
    // And the prepass's normals are written (the plain shading reads them).
    assert!(r.graph.resource(NORMALS).is_some());
}

#[test]
fn debug_views_run_what_they_show() {
    let r = render("sphere_on_plane", Effects::none(), FinalView::Ao);
    assert!(r.graph.running().contains(&"sao"), "the AO view needs SAO");
    assert!(r.graph.culled().contains(&"environment lighting"));
    let r = render("sphere_on_plane", Effects::none(), FinalView::BentNormals);
    assert!(r.graph.node::<SaoEffect>().unwrap().computes_bent_normals());
    let img = read_bytes(gpu(), r.graph.output().unwrap().texture.as_ref().unwrap());
    assert!(
        img.chunks_exact(4).any(|p| p[2] > 200),
        "normals facing the camera are blue"
    );
}

#[test]
fn timings_cover_every_recorded_pass_when_the_adapter_has_timestamps() {
    let scene = sao_scene::procedural::by_name("box_on_plane").unwrap();
    let r = render(
        "box_on_plane",
        Effects::for_procedural("box_on_plane", &scene),
        FinalView::Shaded,
    );
    // Reading never waits: wait for the frame first, then read it.
    gpu()
        .device
        .poll(wgpu::PollType::wait_indefinitely())
        .unwrap();
    let timings = r.graph.read_timings(&gpu().device).unwrap();
    if gpu()
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY)
    {
        let t = timings.expect("timed");
        let passes: Vec<_> = r.graph.recorded().iter().map(|p| &p.pass).collect();
        let timed: Vec<_> = t.iter().map(|p| &p.pass).collect();
        assert_eq!(passes, timed);
        assert!(t.iter().all(|p| p.ms.is_finite() && p.ms >= 0.0));
    } else {
        assert!(timings.is_none());
    }
}

/// A node that only declares (records nothing): for checking allocation.
struct Stub(&'static str, NodeIo);

impl Node for Stub {
    fn name(&self) -> &'static str {
        self.0
    }
    fn io(&self) -> NodeIo {
        self.1.clone()
    }
    fn encode(&self, _: &mut wgpu::CommandEncoder, _: &mut EncodeContext<'_>) {}
}

#[test]
fn non_overlapping_transients_get_the_same_texture() {
    let g = gpu();
    let desc = TextureDesc::full(
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::TEXTURE_BINDING,
    );
    let nodes: Vec<Box<dyn Node>> = vec![
        Box::new(Stub("n0", NodeIo::default().write("a", desc))),
        Box::new(Stub("n1", NodeIo::default().read("a").write("b", desc))),
        Box::new(Stub("n2", NodeIo::default().read("b").write("c", desc))),
        Box::new(Stub(
            "n3",
            NodeIo::default().read("c").read("b").write("out", desc),
        )),
    ];
    let mut graph = Graph::new(&g.device, &g.queue, nodes, "out", GraphOptions::default()).unwrap();
    let scene = sao_scene::procedural::by_name("plane").unwrap();
    let gpu_scene = GpuScene::new(&g.device, &scene).expect("fits");
    let frame = FrameInputs {
        scene: &gpu_scene,
        view: scene.view,
        camera: camera(&scene.view),
        width: 16,
        height: 8,
        visible: &[],
        sao: Default::default(),
    };
    graph.prepare(&g.device, &g.queue, &frame).unwrap();
    let tex = |n| graph.resource(n).unwrap().texture.clone().unwrap();
    assert_eq!(tex("a"), tex("c"), "a dies at n1, c is born at n2");
    assert_ne!(tex("b"), tex("c"), "b is read by n3 with c");
    assert_ne!(tex("b"), tex("out"));
    assert_eq!(graph.allocated_textures(), 3);
    assert_eq!((tex("out").width(), tex("out").height()), (16, 8));
    // Same size again: nothing reallocated; a new size: once more.
    graph.prepare(&g.device, &g.queue, &frame).unwrap();
    assert_eq!(graph.allocations(), 1);
    graph
        .prepare(&g.device, &g.queue, &FrameInputs { width: 8, ..frame })
        .unwrap();
    assert_eq!(graph.allocations(), 2);
    assert!(matches!(
        graph.prepare(&g.device, &g.queue, &FrameInputs { width: 0, ..frame }),
        Err(sao_graph::GraphError::InvalidSize { .. })
    ));
}

#[test]
fn the_second_layer_is_peeled_only_when_sao_reads_it() {
    let scene = sao_scene::procedural::by_name("slab_over_sphere").unwrap();
    let effects = Effects {
        environment: None,
        ..Effects::for_procedural("box_on_plane", &scene)
    };
    let labels = |r: &Rendered| -> Vec<String> {
        r.graph.recorded().iter().map(|p| p.pass.clone()).collect()
    };
    let one = render_layers("slab_over_sphere", effects, FinalView::Ao, false);
    let two = render_layers("slab_over_sphere", effects, FinalView::Ao, true);
    assert!(
        !labels(&one).iter().any(|l| l.contains("peel")),
        "{:?}",
        labels(&one)
    );
    assert!(
        labels(&two).iter().any(|l| l.contains("depth peel")),
        "{:?}",
        labels(&two)
    );
    assert!(
        one.graph
            .resource(sao_graph::names::SECOND_DEPTH)
            .is_none_or(|r| r.texture.is_none())
    );
    let g = gpu();
    let ao = |r: &Rendered| -> Vec<f32> { read_floats(g, texture(r, AO)) };
    let (a, b) = (ao(&one), ao(&two));
    let darker = a.iter().zip(&b).filter(|(x, y)| **y < **x - 0.01).count();
    assert!(
        darker > 20,
        "the slab's hidden underside shades more with two layers: {darker} px"
    );
    // Without AO in the effects and a shaded view, SAO is culled: no peel.
    let none = render_layers(
        "slab_over_sphere",
        Effects {
            ao: None,
            ..effects
        },
        FinalView::Shaded,
        true,
    );
    assert!(
        !labels(&none).iter().any(|l| l.contains("peel")),
        "{:?}",
        labels(&none)
    );
}
