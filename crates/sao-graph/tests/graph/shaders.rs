//! Every WGSL file of the crate parses and validates with naga, as the nodes
//! assemble them (common.wgsl prepended): no GPU needed.

const COMMON: &str = include_str!("../../src/shaders/common.wgsl");

fn validate(name: &str, source: &str) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {e:?}"));
}

#[test]
fn composites_validate() {
    for (name, body) in [
        (
            "env_light.wgsl",
            include_str!("../../src/shaders/env_light.wgsl"),
        ),
        (
            "debug_view.wgsl",
            include_str!("../../src/shaders/debug_view.wgsl"),
        ),
    ] {
        validate(name, &format!("{COMMON}{body}"));
    }
}
