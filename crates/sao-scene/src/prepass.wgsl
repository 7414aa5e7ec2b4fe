// Depth prepass with an optional view-space normal target.
struct Frame {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
}
@group(0) @binding(0) var<uniform> F: Frame;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) view_pos: vec3<f32>,
}

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = F.view_proj * vec4<f32>(p, 1.0);
    out.normal = (F.view * vec4<f32>(n, 0.0)).xyz;
    out.view_pos = (F.view * vec4<f32>(p, 1.0)).xyz;
    return out;
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    let len2 = dot(in.normal, in.normal);
    var n = select(vec3<f32>(0.0, 0.0, 1.0), in.normal * inverseSqrt(len2), len2 > 1.0e-20);
    // Double-sided: the normal always faces the eye.
    if (dot(n, -in.view_pos) < 0.0) {
        n = -n;
    }
    return vec4<f32>(n, 1.0);
}
