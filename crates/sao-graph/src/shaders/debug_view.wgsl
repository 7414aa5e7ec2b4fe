// Debug views: SAO visibility as grey (mode 0), bent normals (mode 1) or
// prepass normals (mode 2) as xyz * 0.5 + 0.5. Sky is a flat grey.

const MODE_AO: u32 = 0u;
const MODE_BENT: u32 = 1u;
const COVERAGE_THRESHOLD: f32 = 0.5;
const SKY_GREY: f32 = 0.2;

struct Debug {
    // x: mode; y: 1 when the bent normals are bound (else normals stand in).
    mode: vec4<u32>,
}

@group(0) @binding(0) var<uniform> D: Debug;
@group(0) @binding(1) var normals: texture_2d<f32>;
@group(0) @binding(2) var ao: texture_2d<f32>;
@group(0) @binding(3) var bent: texture_2d<f32>;
@group(0) @binding(4) var out_color: texture_storage_2d<rgba8unorm, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let dims = vec2<i32>(textureDimensions(out_color));
    let p = vec2<i32>(gid.xy);
    if (any(p >= dims)) {
        return;
    }
    var v = load_clamped(normals, p);
    if (D.mode.x == MODE_BENT && D.mode.y == 1u) {
        v = load_clamped(bent, p);
    }
    var c = vec3<f32>(SKY_GREY);
    if (D.mode.x == MODE_AO) {
        c = vec3<f32>(clamp(load_clamped(ao, p).x, 0.0, 1.0));
    } else if (v.w > COVERAGE_THRESHOLD) {
        c = normalize_or(v.xyz, vec3<f32>(0.0, 0.0, 1.0)) * 0.5 + vec3<f32>(0.5);
    }
    // Already display values: store without the exposure curve.
    textureStore(out_color, p, vec4<f32>(clamp(c, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0));
}
