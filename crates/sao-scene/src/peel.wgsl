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
    // Clipping planes in view space (xyz . p + w >= 0 is kept), the count in clip_count.x.
    clip: array<vec4<f32>, 3>,
    clip_count: vec4<f32>,
}
@group(0) @binding(0) var<uniform> F: Peel;
@group(0) @binding(1) var first_layer: texture_depth_2d;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) view_pos: vec3<f32>,
}

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = F.view_proj * vec4<f32>(p, 1.0);
    out.view_pos = (F.view * vec4<f32>(p, 1.0)).xyz;
    return out;
}

@fragment
fn fs(in: VsOut) {
    let planes = min(u32(max(F.clip_count.x, 0.0)), 3u);
    for (var i = 0u; i < planes; i++) {
        if (dot(F.clip[i].xyz, in.view_pos) + F.clip[i].w < 0.0) {
            discard;
        }
    }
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
    if (-in.view_pos.z < first_depth + F.peel.x) {
        discard;
    }
}
