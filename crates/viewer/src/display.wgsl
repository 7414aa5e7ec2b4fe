// The viewer's composite: one compute pass from the prepass targets, the
// SAO node's output and (for the vertex-AO methods) the prepass's
// interpolated per-vertex accessibility to the Rgba8Unorm image egui shows. The shading formula
// is the scene crate's shading.wgsl, prepended (SKY_COLOR, shade_lit,
// display_encode); the debug views read the node's z pyramid.
struct Params {
    // xyz: direction to the sun in view space.
    sun: vec4<f32>,
    // Camera-space xy = ((pixel + 0.5) * xy + zw) * -z (perspective).
    proj_info: vec4<f32>,
    // 0 with AO, 1 without AO, 2 AO only, 3 split, 4 linear depth,
    // 5 normals reconstructed from depth, 6 one z-pyramid mip, 7 the effects
    // graph's picture with the colours and see-through objects composited.
    mode: u32,
    // Split view: first pixel column of the "after" (with AO) side.
    split_x: u32,
    // Mip level shown by mode 6 (already clamped to the pyramid).
    mip: u32,
    // 1 when depth_ao_only holds the AO-only objects' depth.
    has_mask: u32,
    // Distances mapped to white and black by the depth views, world units.
    depth_range: vec2<f32>,
    // Visibility used by the AO views: AO_SAO, AO_VERTEX or AO_BOTH.
    ao_method: u32,
    // 1 when the transparency targets hold see-through objects to composite.
    has_oit: u32,
    // Mode 7 (the effects graph's picture): 1 when the graph tone-mapped it
    // (environment lighting), 0 when it is plain gamma-encoded shading.
    effects_tonemap: u32,
}
@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var normals: texture_2d<f32>;
@group(0) @binding(2) var ao: texture_2d<f32>;
@group(0) @binding(3) var zpyr: texture_2d<f32>;
@group(0) @binding(4) var depth_all: texture_depth_2d;
@group(0) @binding(5) var depth_ao_only: texture_depth_2d;
@group(0) @binding(6) var out_color: texture_storage_2d<rgba8unorm, write>;
// Per-vertex accessibility; a 1x1 stand-in when ao_method is AO_SAO.
@group(0) @binding(7) var vertex_ao: texture_2d<f32>;
// The prepass's albedo (vertex colours, gamma-encoded) and object id (index + 1, 0 on sky).
@group(0) @binding(8) var albedo: texture_2d<f32>;
@group(0) @binding(9) var object_id: texture_2d<u32>;
// Per object: an override colour (linear rgb) where w is 1.
@group(0) @binding(10) var<storage, read> tints: array<vec4<f32>>;
// Weighted blended OIT (sao_scene::oit): the weighted sum and the revealage.
@group(0) @binding(11) var oit_accum: texture_2d<f32>;
@group(0) @binding(12) var oit_reveal: texture_2d<f32>;
// Mode 7: the effects graph's picture (a grey DEFAULT_ALBEDO material, gamma-
// encoded, tone-mapped when effects_tonemap is 1); a 1x1 stand-in otherwise.
@group(0) @binding(13) var effects_lit: texture_2d<f32>;

const AO_SAO: u32 = 0u;
const AO_VERTEX: u32 = 1u;
const AO_BOTH: u32 = 2u;

const SKY = SKY_COLOR;

// Display-referred grey for a camera-space z (negative; sky below -1e29).
fn depth_grey(z: f32) -> vec3<f32> {
    if (z < -1e29) {
        return SKY;
    }
    let d = max(-z, 1e-6);
    let t = log(d / P.depth_range.x) / log(P.depth_range.y / P.depth_range.x);
    return vec3<f32>(1.0 - clamp(t, 0.0, 1.0));
}

// `p` clamped into a texture of `size` texels (every load below goes through it).
fn inside(p: vec2<i32>, size: vec2<u32>) -> vec2<i32> {
    return clamp(p, vec2<i32>(0), vec2<i32>(size) - 1);
}

// The visibility of the selected AO method at `p`, given SAO's `sao`.
fn visibility(p: vec2<i32>, sao: f32) -> f32 {
    let v = clamp(textureLoad(vertex_ao, inside(p, textureDimensions(vertex_ao)), 0).x, 0.0, 1.0);
    let s = clamp(sao, 0.0, 1.0);
    switch P.ao_method {
        case AO_VERTEX: {
            return v;
        }
        case AO_BOTH: {
            return s * v;
        }
        case AO_SAO, default: {
            return s;
        }
    }
}

// The linear albedo at `p`: the object's override colour, else its vertex colour.
fn albedo_at(p: vec2<i32>) -> vec3<f32> {
    let id = textureLoad(object_id, inside(p, textureDimensions(object_id)), 0).x;
    let n = arrayLength(&tints);
    if (id > 0u && id <= n) {
        let t = tints[id - 1u];
        if (t.w > 0.5) {
            return clamp(t.xyz, vec3<f32>(0.0), vec3<f32>(1.0));
        }
    }
    let a = clamp(textureLoad(albedo, inside(p, textureDimensions(albedo)), 0).xyz, vec3<f32>(0.0), vec3<f32>(1.0));
    return pow(max(a, vec3<f32>(1e-6)), vec3<f32>(2.2));
}

fn cs_pos(p: vec2<i32>) -> vec3<f32> {
    let z = textureLoad(zpyr, inside(p, textureDimensions(zpyr, 0)), 0).x;
    return vec3<f32>((vec2<f32>(p) + 0.5) * P.proj_info.xy + P.proj_info.zw, 1.0) * vec3<f32>(-z, -z, z);
}

// Normal from the z buffer: the smaller one-sided difference on each axis.
fn reconstructed_normal(p: vec2<i32>, dims: vec2<i32>) -> vec3<f32> {
    let c = cs_pos(p);
    let l = cs_pos(max(p - vec2<i32>(1, 0), vec2<i32>(0)));
    let r = cs_pos(min(p + vec2<i32>(1, 0), dims - 1));
    let u = cs_pos(max(p - vec2<i32>(0, 1), vec2<i32>(0)));
    let d = cs_pos(min(p + vec2<i32>(0, 1), dims - 1));
    let dx = select(c - l, r - c, abs(r.z - c.z) < abs(c.z - l.z));
    let dy = select(c - u, d - c, abs(d.z - c.z) < abs(c.z - u.z));
    return normalize(cross(dy, dx));
}

// The effects graph's display transform and its inverse (sao-graph's
// common.wgsl `display`: 1 - exp(-x * EXPOSURE), EXPOSURE 1, then gamma 2.2;
// its plain shading: shading.wgsl's display_encode). The unit test
// `render::tests::the_effects_decode_follows_the_graphs_display_transform`
// fails if sao-graph's constants change.
fn effects_decode(v: vec3<f32>) -> vec3<f32> {
    let m = pow(clamp(v, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(2.2));
    if (P.effects_tonemap == 1u) {
        return -log(max(vec3<f32>(1.0) - m, vec3<f32>(1e-6)));
    }
    return m;
}

fn effects_encode(c: vec3<f32>) -> vec4<f32> {
    if (P.effects_tonemap == 1u) {
        let mapped = vec3<f32>(1.0) - exp(-max(c, vec3<f32>(0.0)));
        return vec4<f32>(pow(clamp(mapped, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2)), 1.0);
    }
    return display_encode(c);
}

// The see-through objects at `p`: their weighted average colour (linear,
// for display_encode) in rgb, the revealage (the share of what lies behind
// that shows through) in w.
fn see_through_at(p: vec2<i32>) -> vec4<f32> {
    let acc = textureLoad(oit_accum, inside(p, textureDimensions(oit_accum)), 0);
    let reveal = clamp(textureLoad(oit_reveal, inside(p, textureDimensions(oit_reveal)), 0).x, 0.0, 1.0);
    let mean = clamp(acc.rgb / max(acc.a, 1e-5), vec3<f32>(0.0), vec3<f32>(1.0));
    return vec4<f32>(mean, reveal);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let dims = vec2<i32>(textureDimensions(out_color));
    let p = vec2<i32>(gid.xy);
    if (any(p >= dims)) {
        return;
    }
    let nw = textureLoad(normals, inside(p, textureDimensions(normals)), 0);
    let a = visibility(p, textureLoad(ao, inside(p, textureDimensions(ao)), 0).x);
    let z = textureLoad(zpyr, inside(p, textureDimensions(zpyr, 0)), 0).x;
    var c: vec3<f32>;
    switch P.mode {
        case 4u: {
            c = depth_grey(z);
        }
        case 5u: {
            if (z < -1e29) {
                c = SKY;
            } else {
                c = reconstructed_normal(p, dims) * 0.5 + 0.5;
            }
        }
        case 6u: {
            let lp = min(p >> vec2<u32>(P.mip), vec2<i32>(textureDimensions(zpyr, P.mip)) - 1);
            c = depth_grey(textureLoad(zpyr, lp, i32(P.mip)).x);
        }
        case 7u: {
            // The graph shaded a grey material: its radiance scaled by the
            // albedo over that grey is the object's colour under the same
            // light (both composites are linear in the albedo); sky as drawn.
            c = effects_decode(textureLoad(effects_lit, inside(p, textureDimensions(effects_lit)), 0).rgb);
            let id = textureLoad(object_id, inside(p, textureDimensions(object_id)), 0).x;
            if (id > 0u) {
                c = c * albedo_at(p) / DEFAULT_ALBEDO;
            }
            if (P.has_oit == 1u) {
                // The see-through surfaces as the other views show them
                // (their colour displayed by display_encode, taken back to
                // the graph's radiance), blended in that radiance.
                let s = see_through_at(p);
                let mean = effects_decode(display_encode(s.rgb).rgb);
                c = c * s.w + mean * (1.0 - s.w);
            }
            textureStore(out_color, p, effects_encode(c));
            return;
        }
        default: {
            let d = textureLoad(depth_all, inside(p, textureDimensions(depth_all)), 0);
            let mask = textureLoad(depth_ao_only, inside(p, textureDimensions(depth_ao_only)), 0);
            let ao_only_here = P.has_mask == 1u && d > 0.0 && d == mask;
            var with_ao = P.mode != 1u;
            if (P.mode == 3u) {
                with_ao = u32(p.x) >= P.split_x;
            }
            if (nw.w < 0.5) {
                c = SKY;
            } else if (P.mode == 2u || ao_only_here) {
                c = vec3<f32>(a);
            } else {
                c = shade_lit_albedo(nw.xyz, P.sun.xyz, select(1.0, a, with_ao), albedo_at(p));
            }
            if (P.has_oit == 1u && P.mode != 2u) {
                // Over the opaque frame: the see-through surfaces' colour,
                // covering 1 - revealage of it (not in the AO-only view:
                // see-through objects are not in the AO).
                let s = see_through_at(p);
                c = c * s.w + s.rgb * (1.0 - s.w);
            }
            if (P.mode == 3u && (u32(p.x) == P.split_x || u32(p.x) + 1u == P.split_x)) {
                c = vec3<f32>(1.0, 0.85, 0.2);
            }
        }
    }
    // Gamma-encoded like shade.wgsl; egui shows Rgba8Unorm values as gamma-space colours.
    textureStore(out_color, p, display_encode(c));
}
