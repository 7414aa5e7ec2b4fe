//! The WGSL kernel parses and validates with naga (no GPU needed), and its
//! `Node` struct has the Rust layout.

use sao_vertex_ao::gpu::SHADER;

#[test]
fn wgsl_validates() {
    let module = naga::front::wgsl::parse_str(SHADER)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(SHADER)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{e:?}"));
    drop(info);
    let node = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some("Node"))
        .expect("Node struct");
    let size = node.1.inner.size(module.to_ctx());
    assert_eq!(size as usize, size_of::<sao_vertex_ao::Node>());
}
