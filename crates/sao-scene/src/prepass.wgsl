// Depth prepass with an optional view-space normal target and, for scenes
// with per-vertex ambient occlusion, an optional accessibility target (the
// per-vertex value interpolated over each triangle).
struct Frame {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
}
@group(0) @binding(0) var<uniform> F: Frame;

// Accessibility where nothing occludes (sky, scenes without vertex AO).
const OPEN: f32 = 1.0;
// Below this squared length an interpolated normal has no direction.
const MIN_NORMAL_LEN2: f32 = 1.0e-20;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) view_pos: vec3<f32>,
}

struct VsOutAo {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) view_pos: vec3<f32>,
    @location(2) access: f32,
}

struct NormalsAo {
    @location(0) normal: vec4<f32>,
    @location(1) access: f32,
}

fn transform(p: vec3<f32>, n: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = F.view_proj * vec4<f32>(p, 1.0);
    out.normal = (F.view * vec4<f32>(n, 0.0)).xyz;
    out.view_pos = (F.view * vec4<f32>(p, 1.0)).xyz;
    return out;
}

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> VsOut {
    return transform(p, n);
}

// `ao`: bent normal xyz (unused here), accessibility in w.
@vertex
fn vs_ao(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) ao: vec4<f32>) -> VsOutAo {
    let base = transform(p, n);
    var out: VsOutAo;
    out.clip = base.clip;
    out.normal = base.normal;
    out.view_pos = base.view_pos;
    out.access = ao.w;
    return out;
}

// Unit view-space normal, double-sided: it always faces the eye.
fn facing_normal(normal: vec3<f32>, view_pos: vec3<f32>) -> vec4<f32> {
    let len2 = dot(normal, normal);
    var n = select(vec3<f32>(0.0, 0.0, 1.0), normal * inverseSqrt(max(len2, MIN_NORMAL_LEN2)), len2 > MIN_NORMAL_LEN2);
    if (dot(n, -view_pos) < 0.0) {
        n = -n;
    }
    return vec4<f32>(n, 1.0);
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    return facing_normal(in.normal, in.view_pos);
}

@fragment
fn fs_normals_ao(in: VsOutAo) -> NormalsAo {
    return NormalsAo(facing_normal(in.normal, in.view_pos), clamp(in.access, 0.0, 1.0));
}

@fragment
fn fs_normals_open(in: VsOut) -> NormalsAo {
    return NormalsAo(facing_normal(in.normal, in.view_pos), OPEN);
}

@fragment
fn fs_ao(in: VsOutAo) -> @location(0) f32 {
    return clamp(in.access, 0.0, 1.0);
}

@fragment
fn fs_open(in: VsOut) -> @location(0) f32 {
    return OPEN;
}
