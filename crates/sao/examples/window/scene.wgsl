// The example's two raster passes over one world-space mesh: a depth-only
// prepass (vs alone) and a shading pass (vs + fs) that multiplies the
// ambient term by the node's visibility.

struct Frame {
    view_proj: mat4x4<f32>,
    // xyz: unit direction toward the sun (world space); w unused.
    sun_dir: vec4<f32>,
    // rgb: sun radiance; a unused.
    sun_color: vec4<f32>,
    // rgb: ambient (sky) radiance; a: 1 to read the node's visibility,
    // 0 for ambient occlusion off (visibility 1).
    ambient: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
// The node's output (R32Float: .r visibility).
// Not filterable: read with textureLoad at the fragment's pixel.
@group(0) @binding(1) var visibility: texture_2d<f32>;

struct VsOut {
    // Invariant: both passes compute bit-identical depth from the same
    // vertices, so the shading pass's GreaterEqual test keeps exactly the
    // prepass's surfaces.
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) albedo: vec3<f32>,
}

@vertex
fn vs(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) albedo: vec3<f32>,
) -> VsOut {
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(position, 1.0);
    out.normal = normal;
    out.albedo = albedo;
    return out;
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    var v = 1.0;
    if frame.ambient.a > 0.5 {
        v = textureLoad(visibility, vec2<i32>(in.clip.xy), 0).r;
    }
    let n = normalize(in.normal);
    let direct = frame.sun_color.rgb * max(dot(n, frame.sun_dir.xyz), 0.0);
    let ambient = frame.ambient.rgb * v;
    return vec4<f32>(in.albedo * (ambient + direct), 1.0);
}
