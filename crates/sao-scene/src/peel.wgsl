// Depth peel: the second depth layer of a scene. Renders the geometry again
// (two-sided) into a second depth target and keeps, per pixel, the nearest
// fragment whose view depth is at least Delta behind the first layer's at
// the same pixel; where the first layer is sky, nothing. Reads the first
// layer's depth (sample 0 when multisampled); writes only depth.
struct Peel {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // The projection's depth rows: clip z = a z + b, clip w = c z + d for
    // view-space z, so a stored depth s gives z = (b - s d) / (s c - a).
    depth_rows: vec4<f32>,
    // x: Delta (world units of view depth), y: the first layer's clear
    // value (sky), zw unused.
    peel: vec4<f32>,
}
@group(0) @binding(0) var<uniform> F: Peel;
@group(0) @binding(1) var first_layer: texture_depth_2d;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) view_z: f32,
}

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = F.view_proj * vec4<f32>(p, 1.0);
    out.view_z = (F.view * vec4<f32>(p, 1.0)).z;
    return out;
}

@fragment
fn fs(in: VsOut) {
    let dims = vec2<i32>(textureDimensions(first_layer));
    let px = clamp(vec2<i32>(in.clip.xy), vec2<i32>(0), dims - 1);
    let s = textureLoad(first_layer, px, 0);
    if (s == F.peel.y) {
        // Sky in the first layer: nothing lies behind it.
        discard;
    }
    let r = F.depth_rows;
    let den = s * r.z - r.x;
    // A degenerate row (never for a valid projection) keeps nothing.
    if (abs(den) < 1.0e-30) {
        discard;
    }
    let first_depth = -(r.y - s * r.w) / den;
    if (-in.view_z < first_depth + F.peel.x) {
        discard;
    }
}
