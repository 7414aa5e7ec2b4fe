// Weighted blended order-independent transparency (McGuire and Bavoil,
// JCGT 2013): see-through objects, shaded without AO (they are not in the
// depth SAO reads), depth-tested against the opaque depth without writing
// it, accumulated into a premultiplied weighted sum (accum, additive) and a
// revealage product (reveal, multiplied by 1 - alpha). shading.wgsl is
// prepended (shade_lit_albedo). The composite is the caller's:
// colour = opaque * reveal + accum.rgb / max(accum.a, 1e-5) * (1 - reveal).
struct Frame {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // xyz: direction to the sun in view space.
    sun: vec4<f32>,
    // Clipping planes in view space (xyz . p + w >= 0 is kept), the count in clip_count.x.
    clip: array<vec4<f32>, 3>,
    clip_count: vec4<f32>,
}
@group(0) @binding(0) var<uniform> F: Frame;
// Per object: rgb override colour in xyz where w >= 0.5 (else the vertex colour).
@group(0) @binding(1) var<storage, read> tints: array<vec4<f32>>;
// Per object: opacity in [0, 1].
@group(0) @binding(2) var<storage, read> opacity: array<f32>;

// Below this squared length an interpolated normal has no direction.
const MIN_NORMAL_LEN2: f32 = 1.0e-20;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) view_pos: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) @interpolate(flat) object: u32,
}

struct Accumulated {
    @location(0) accum: vec4<f32>,
    @location(1) reveal: f32,
}

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(3) color: vec4<f32>, @location(4) object: u32) -> VsOut {
    var out: VsOut;
    out.clip = F.view_proj * vec4<f32>(p, 1.0);
    out.normal = (F.view * vec4<f32>(n, 0.0)).xyz;
    out.view_pos = (F.view * vec4<f32>(p, 1.0)).xyz;
    out.color = color;
    out.object = object;
    return out;
}

// The paper's depth weight (its equation 9 form), clamped to [1e-2, 3e3]:
// nearer surfaces weigh more; |z| in world units.
fn weight(z: f32, alpha: f32) -> f32 {
    let d = abs(z);
    let w = 10.0 / (1e-5 + pow(d / 5.0, 2.0) + pow(d / 200.0, 6.0));
    return alpha * clamp(w, 1e-2, 3e3);
}

@fragment
fn fs(in: VsOut) -> Accumulated {
    let planes = min(u32(max(F.clip_count.x, 0.0)), 3u);
    for (var i = 0u; i < planes; i++) {
        if (dot(F.clip[i].xyz, in.view_pos) + F.clip[i].w < 0.0) {
            discard;
        }
    }
    let count = arrayLength(&opacity);
    let id = min(in.object, max(count, 1u) - 1u);
    let alpha = clamp(opacity[id], 0.0, 1.0);
    var albedo = pow(max(clamp(in.color.rgb, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1e-6)), vec3<f32>(2.2));
    if (id < arrayLength(&tints)) {
        let t = tints[id];
        if (t.w >= 0.5) {
            albedo = clamp(t.xyz, vec3<f32>(0.0), vec3<f32>(1.0));
        }
    }
    let len2 = dot(in.normal, in.normal);
    var n = select(vec3<f32>(0.0, 0.0, 1.0), in.normal * inverseSqrt(max(len2, MIN_NORMAL_LEN2)), len2 > MIN_NORMAL_LEN2);
    if (dot(n, -in.view_pos) < 0.0) {
        n = -n;
    }
    let c = shade_lit_albedo(n, F.sun.xyz, 1.0, albedo);
    let w = weight(in.view_pos.z, alpha);
    return Accumulated(vec4<f32>(c * alpha, alpha) * w, alpha);
}
