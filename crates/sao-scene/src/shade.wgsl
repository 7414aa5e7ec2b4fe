// Shading composite (shading.wgsl is prepended: the formula lives there):
// visibility from SAO scales the ambient term (mode 0), is ignored (mode 1),
// or is shown alone (mode 2).
struct Shade {
    // xyz: direction to the sun in view space; w: mode (0 with AO, 1 without, 2 AO only).
    sun: vec4<f32>,
}
@group(0) @binding(0) var<uniform> S: Shade;
@group(0) @binding(1) var normals: texture_2d<f32>;
@group(0) @binding(2) var ao: texture_2d<f32>;
@group(0) @binding(3) var out_color: texture_storage_2d<rgba8unorm, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let dims = vec2<i32>(textureDimensions(out_color));
    let p = vec2<i32>(gid.xy);
    if (any(p >= dims)) {
        return;
    }
    let a = textureLoad(ao, clamp(p, vec2<i32>(0), vec2<i32>(textureDimensions(ao)) - 1), 0);
    let nw = textureLoad(normals, clamp(p, vec2<i32>(0), vec2<i32>(textureDimensions(normals)) - 1), 0);
    let mode = i32(S.sun.w);
    var c: vec3<f32>;
    if (nw.w < 0.5) {
        c = SKY_COLOR;
    } else if (mode == 2) {
        c = vec3<f32>(a.x);
    } else {
        c = shade_lit(nw.xyz, S.sun.xyz, select(a.x, 1.0, mode == 1));
    }
    textureStore(out_color, p, display_encode(c));
}
