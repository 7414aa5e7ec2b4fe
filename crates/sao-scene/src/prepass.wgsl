// Depth prepass with an optional view-space normal target and, for scenes
// with per-vertex ambient occlusion, an optional accessibility target (the
// per-vertex value interpolated over each triangle).
struct Frame {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // Clipping planes in view space (xyz . p + w >= 0 is kept), the count in clip_count.x.
    clip: array<vec4<f32>, 3>,
    clip_count: vec4<f32>,
}
@group(0) @binding(0) var<uniform> F: Frame;

// Whether this pipeline tests the clipping planes (a prepass built with clipping).
override CLIP: bool = false;

// Whether a view-space point lies outside a clipping plane.
fn clipped(view_pos: vec3<f32>) -> bool {
    if (!CLIP) {
        return false;
    }
    let n = min(u32(max(F.clip_count.x, 0.0)), 3u);
    for (var i = 0u; i < n; i++) {
        if (dot(F.clip[i].xyz, view_pos) + F.clip[i].w < 0.0) {
            return true;
        }
    }
    return false;
}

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
    if (clipped(in.view_pos)) {
        discard;
    }
    return facing_normal(in.normal, in.view_pos);
}

@fragment
fn fs_normals_ao(in: VsOutAo) -> NormalsAo {
    if (clipped(in.view_pos)) {
        discard;
    }
    return NormalsAo(facing_normal(in.normal, in.view_pos), clamp(in.access, 0.0, 1.0));
}

@fragment
fn fs_normals_open(in: VsOut) -> NormalsAo {
    if (clipped(in.view_pos)) {
        discard;
    }
    return NormalsAo(facing_normal(in.normal, in.view_pos), OPEN);
}

@fragment
fn fs_ao(in: VsOutAo) -> @location(0) f32 {
    if (clipped(in.view_pos)) {
        discard;
    }
    return clamp(in.access, 0.0, 1.0);
}

@fragment
fn fs_open(in: VsOut) -> @location(0) f32 {
    if (clipped(in.view_pos)) {
        discard;
    }
    return OPEN;
}

// The surface prepass (Prepass::with_surface): also the albedo (the vertex
// colour, gamma-encoded as uploaded) and the object's index + 1 (from the
// per-vertex object index) for the composite and for picking.
struct VsOutSurface {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) view_pos: vec3<f32>,
    @location(2) access: f32,
    @location(3) color: vec4<f32>,
    @location(4) @interpolate(flat) id: u32,
}

struct Surface {
    @location(0) normal: vec4<f32>,
    @location(1) albedo: vec4<f32>,
    @location(2) id: u32,
}

struct SurfaceAo {
    @location(0) normal: vec4<f32>,
    @location(1) access: f32,
    @location(2) albedo: vec4<f32>,
    @location(3) id: u32,
}

fn surface_out(p: vec3<f32>, n: vec3<f32>, color: vec4<f32>, object: u32, access: f32) -> VsOutSurface {
    let base = transform(p, n);
    var out: VsOutSurface;
    out.clip = base.clip;
    out.normal = base.normal;
    out.view_pos = base.view_pos;
    out.access = access;
    out.color = color;
    out.id = object + 1u;
    return out;
}

@vertex
fn vs_surface(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(3) color: vec4<f32>, @location(4) object: u32) -> VsOutSurface {
    return surface_out(p, n, color, object, OPEN);
}

@vertex
fn vs_surface_ao(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) ao: vec4<f32>, @location(3) color: vec4<f32>, @location(4) object: u32) -> VsOutSurface {
    return surface_out(p, n, color, object, ao.w);
}

@fragment
fn fs_surface(in: VsOutSurface) -> Surface {
    if (clipped(in.view_pos)) {
        discard;
    }
    return Surface(facing_normal(in.normal, in.view_pos), clamp(in.color, vec4<f32>(0.0), vec4<f32>(1.0)), in.id);
}

@fragment
fn fs_surface_ao(in: VsOutSurface) -> SurfaceAo {
    if (clipped(in.view_pos)) {
        discard;
    }
    return SurfaceAo(facing_normal(in.normal, in.view_pos), clamp(in.access, 0.0, 1.0), clamp(in.color, vec4<f32>(0.0), vec4<f32>(1.0)), in.id);
}

// Depth only, for a prepass with clipping and no colour target.
@fragment
fn fs_depth(in: VsOut) {
    if (clipped(in.view_pos)) {
        discard;
    }
}
