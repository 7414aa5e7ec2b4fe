//! The planner on declarations alone (no GPU): culling, dead outputs,
//! transient reuse, and the build-time errors.

use sao_graph::plan::compile;
use sao_graph::{GraphError, NodeIo, TextureDesc};

fn colour() -> TextureDesc {
    TextureDesc::full(
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
    )
}

fn io(reads: &[&'static str], writes: &[&'static str]) -> NodeIo {
    writes.iter().fold(
        reads.iter().fold(NodeIo::default(), |io, r| io.read(r)),
        |io, w| io.write(w, colour()),
    )
}

#[test]
fn unread_nodes_are_culled_and_order_puts_writers_first() {
    // Registered out of order on purpose; "unused" writes what nothing reads.
    let nodes = [
        ("composite", io(&["a", "b"], &["out"])),
        ("unused", io(&["a"], &["c"])),
        ("make a", io(&[], &["a"])),
        ("make b", io(&["a"], &["b"])),
    ];
    let plan = compile(&nodes, "out").unwrap();
    let names: Vec<_> = plan.order.iter().map(|&i| nodes[i].0).collect();
    assert_eq!(names, ["make a", "make b", "composite"]);
    assert_eq!(plan.culled, [1]);
    assert!(!plan.is_live("c"), "a culled node's output is dead");
    assert!(plan.resource("c").unwrap().slot.is_none());
}

#[test]
fn an_output_no_running_node_reads_is_dead_but_its_writer_runs() {
    let nodes = [
        ("prepass", io(&[], &["depth", "normals"])),
        ("ao", io(&["depth"], &["out"])),
    ];
    let plan = compile(&nodes, "out").unwrap();
    assert_eq!(plan.order, [0, 1]);
    assert!(plan.is_live("depth"));
    assert!(!plan.is_live("normals"));
    assert_eq!(plan.slots.len(), 2, "depth and out only");
}

#[test]
fn non_overlapping_transients_share_a_texture() {
    // a -> b -> c -> out: `a` is dead after node 1 reads it, `c` is written by
    // node 2, so `a` and `c` (same descriptor) can share; `b` overlaps both.
    let nodes = [
        ("n0", io(&[], &["a"])),
        ("n1", io(&["a"], &["b"])),
        ("n2", io(&["b"], &["c"])),
        ("n3", io(&["c"], &["out"])),
    ];
    let plan = compile(&nodes, "out").unwrap();
    let slot = |n| plan.resource(n).unwrap().slot.unwrap();
    assert_eq!(slot("a"), slot("c"), "a ends at n1, c starts at n2");
    assert_ne!(slot("a"), slot("b"), "b is written while a is read");
    assert_ne!(slot("b"), slot("c"), "c is written while b is read");
    assert_eq!(slot("b"), slot("out"), "b ends at n2, out starts at n3");
    assert_eq!(plan.slots.len(), 2, "a/c and b/out");
}

#[test]
fn overlapping_or_incompatible_transients_do_not_share() {
    // n2 reads both a and b: a is alive when b is written.
    let nodes = [
        ("n0", io(&[], &["a"])),
        ("n1", io(&[], &["b"])),
        ("n2", io(&["a", "b"], &["out"])),
    ];
    let plan = compile(&nodes, "out").unwrap();
    let slots: std::collections::HashSet<_> = ["a", "b", "out"]
        .map(|n| plan.resource(n).unwrap().slot.unwrap())
        .into();
    assert_eq!(slots.len(), 3);

    // Same lifetimes as the sharing case but a different format for c.
    let depth = TextureDesc::full(
        wgpu::TextureFormat::Depth32Float,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let nodes = [
        ("n0", NodeIo::default().write("a", colour())),
        ("n1", NodeIo::default().read("a").write("b", colour())),
        ("n2", NodeIo::default().read("b").write("c", depth)),
        ("n3", NodeIo::default().read("c").write("out", colour())),
    ];
    let plan = compile(&nodes, "out").unwrap();
    let slot = |n| plan.resource(n).unwrap().slot.unwrap();
    assert_ne!(slot("a"), slot("c"));
    // But out may now take a's slot: a is dead before out is written.
    assert_eq!(slot("a"), slot("out"));
}

#[test]
fn half_size_transients_do_not_share_with_full_size() {
    let half = TextureDesc {
        divisor: 2,
        ..colour()
    };
    let nodes = [
        ("n0", NodeIo::default().write("a", half)),
        ("n1", NodeIo::default().read("a").write("b", colour())),
        ("n2", NodeIo::default().read("b").write("c", colour())),
        ("n3", NodeIo::default().read("c").write("out", half)),
    ];
    let plan = compile(&nodes, "out").unwrap();
    let slot = |n| plan.resource(n).unwrap().slot.unwrap();
    assert_eq!(slot("a"), slot("out"));
    assert_ne!(slot("a"), slot("c"));
    assert_eq!(plan.slots[slot("a")].size(640, 360), (320, 180));
}

#[test]
fn missing_input_names_node_and_resource() {
    let nodes = [
        ("prepass", io(&[], &["depth"])),
        ("lighting", io(&["depth", "bent_normals"], &["out"])),
    ];
    let err = compile(&nodes, "out").unwrap_err();
    assert!(
        matches!(
            err,
            GraphError::MissingInput {
                node: "lighting",
                resource: "bent_normals"
            }
        ),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("lighting") && msg.contains("bent_normals"),
        "{msg}"
    );
}

#[test]
fn missing_input_is_rejected_even_in_a_culled_node() {
    let nodes = [
        ("prepass", io(&[], &["out"])),
        ("debug", io(&["nothing"], &["debug"])),
    ];
    let err = compile(&nodes, "out").unwrap_err();
    assert!(
        matches!(
            err,
            GraphError::MissingInput {
                node: "debug",
                resource: "nothing"
            }
        ),
        "{err:?}"
    );
}

#[test]
fn cycle_names_node_and_resource() {
    let nodes = [
        ("a", io(&["from b"], &["from a"])),
        ("b", io(&["from a"], &["from b"])),
        ("out", io(&["from b"], &["out"])),
    ];
    let err = compile(&nodes, "out").unwrap_err();
    match &err {
        GraphError::Cycle { node, resource } => {
            // Whichever node the walk re-enters, the resource is the edge into it.
            assert!(
                (*node, *resource) == ("b", "from a") || (*node, *resource) == ("a", "from b"),
                "{err:?}"
            );
        }
        other => panic!("expected a cycle, got {other:?}"),
    }
    assert!(err.to_string().contains("cycle"));

    let self_loop = [("feedback", io(&["x"], &["x"]))];
    let err = compile(&self_loop, "x").unwrap_err();
    assert!(
        matches!(
            err,
            GraphError::Cycle {
                node: "feedback",
                resource: "x"
            }
        ),
        "{err:?}"
    );
}

#[test]
fn two_writers_and_a_missing_output_are_rejected() {
    let nodes = [("a", io(&[], &["x"])), ("b", io(&[], &["x"]))];
    let err = compile(&nodes, "x").unwrap_err();
    assert!(
        matches!(
            err,
            GraphError::DuplicateWriter {
                resource: "x",
                first: "a",
                second: "b"
            }
        ),
        "{err:?}"
    );
    let nodes = [("a", io(&[], &["x"]))];
    let err = compile(&nodes, "y").unwrap_err();
    assert!(
        matches!(err, GraphError::MissingOutput { resource: "y" }),
        "{err:?}"
    );
}

#[test]
fn a_kept_write_is_allocated_while_its_writer_runs() {
    let nodes = [
        (
            "prepass",
            NodeIo::default()
                .write_kept("depth", colour())
                .write("normals", colour()),
        ),
        (
            "shade",
            NodeIo::default().read("normals").write("out", colour()),
        ),
        ("unused", NodeIo::default().write_kept("scratch", colour())),
    ];
    let plan = compile(&nodes, "out").unwrap();
    assert!(
        plan.is_live("depth"),
        "nothing reads depth, but the prepass tests against it"
    );
    assert_eq!(plan.resource("depth").unwrap().lifetime, Some((0, 0)));
    assert!(!plan.is_live("scratch"), "a culled node keeps nothing");
}
