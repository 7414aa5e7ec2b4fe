// Shading composite: a grey material under a sun and a sky-coloured ambient
// term; visibility from SAO scales the ambient term only (mode 0), is
// ignored (mode 1), or is shown alone (mode 2).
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
        c = vec3<f32>(0.62, 0.72, 0.86); // sky
    } else if (mode == 2) {
        c = vec3<f32>(a.x);
    } else {
        let n = nw.xyz;
        let vis = select(a.x, 1.0, mode == 1);
        let sky_light = mix(vec3<f32>(0.25, 0.22, 0.2), vec3<f32>(0.45, 0.5, 0.6), 0.5 + 0.5 * n.y);
        let sun = max(dot(n, S.sun.xyz), 0.0) * vec3<f32>(0.75, 0.7, 0.6);
        c = vec3<f32>(0.8) * (sky_light * vis + sun);
    }
    textureStore(out_color, p, vec4<f32>(pow(clamp(c, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2)), 1.0));
}
