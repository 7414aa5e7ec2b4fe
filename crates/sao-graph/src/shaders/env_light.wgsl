// Environment lighting composite: order-2 SH environment integrated over a
// cosine-weighted cone around the bent normal (else the surface normal),
// cone half-angle alpha with sin^2(alpha) = A (SAO visibility). Sky pixels
// show the environment's radiance along the view ray.

// Sloan's SH basis constants, bands 0..2.
const SH_Y0: f32 = 0.282094792;
const SH_Y1: f32 = 0.488602512;
const SH_Y2_OFF: f32 = 1.092548431;
const SH_Y2_ZZ: f32 = 0.315391565;
const SH_Y2_XY: f32 = 0.546274215;
// A texel with w above this is geometry (prepass normals, bent normals).
const COVERAGE_THRESHOLD: f32 = 0.5;

struct Env {
    // rgb coefficients, index l^2 + l + m; w unused.
    sh: array<vec4<f32>, 9>,
    // Columns of the view-to-world rotation (xyz).
    view_to_world: array<vec4<f32>, 3>,
    // x: tan(fov_y / 2) * aspect, y: tan(fov_y / 2), z: 1 perspective / 0 orthographic, w: intensity.
    ray: vec4<f32>,
    // x: read AO (1/0), y: read bent normals (1/0), z: albedo, w: unused.
    flags: vec4<f32>,
}

@group(0) @binding(0) var<uniform> E: Env;
@group(0) @binding(1) var normals: texture_2d<f32>;
@group(0) @binding(2) var ao: texture_2d<f32>;
@group(0) @binding(3) var bent: texture_2d<f32>;
@group(0) @binding(4) var out_color: texture_storage_2d<rgba8unorm, write>;

fn to_world(v: vec3<f32>) -> vec3<f32> {
    return E.view_to_world[0].xyz * v.x + E.view_to_world[1].xyz * v.y + E.view_to_world[2].xyz * v.z;
}

// sum_l w[l] sum_m L_lm Y_lm(d), d unit.
fn sh_weighted(d: vec3<f32>, w: vec3<f32>) -> vec3<f32> {
    var r = E.sh[0].xyz * (SH_Y0 * w.x);
    r += (E.sh[1].xyz * d.y + E.sh[2].xyz * d.z + E.sh[3].xyz * d.x) * (SH_Y1 * w.y);
    r += (E.sh[4].xyz * (SH_Y2_OFF * d.x * d.y)
        + E.sh[5].xyz * (SH_Y2_OFF * d.y * d.z)
        + E.sh[6].xyz * (SH_Y2_ZZ * (3.0 * d.z * d.z - 1.0))
        + E.sh[7].xyz * (SH_Y2_OFF * d.x * d.z)
        + E.sh[8].xyz * (SH_Y2_XY * (d.x * d.x - d.y * d.y))) * w.z;
    return r;
}

// Zonal weights of the cosine cone whose sin^2(half-angle) is a.
fn cone_weights(a: f32) -> vec3<f32> {
    let t = sqrt(max(1.0 - a, 0.0));
    return vec3<f32>(PI * a, 2.0 * PI * (1.0 - t * t * t) / 3.0, PI * a * (1.0 + 3.0 * t * t) / 4.0);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let dims = vec2<i32>(textureDimensions(out_color));
    let p = vec2<i32>(gid.xy);
    if (any(p >= dims)) {
        return;
    }
    let nw = load_clamped(normals, p);
    let intensity = E.ray.w;
    var c: vec3<f32>;
    if (nw.w < COVERAGE_THRESHOLD) {
        let uv = (vec2<f32>(p) + vec2<f32>(0.5)) / vec2<f32>(dims);
        let ndc = vec2<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
        let ray = select(vec3<f32>(0.0, 0.0, -1.0), vec3<f32>(ndc * E.ray.xy, -1.0), E.ray.z > 0.5);
        let d = normalize_or(to_world(ray), vec3<f32>(0.0, 1.0, 0.0));
        c = max(sh_weighted(d, vec3<f32>(1.0)), vec3<f32>(0.0)) * intensity;
    } else {
        let n = normalize_or(nw.xyz, vec3<f32>(0.0, 0.0, 1.0));
        var a = 1.0;
        if (E.flags.x > 0.5) {
            a = clamp(load_clamped(ao, p).x, 0.0, 1.0);
        }
        var axis = n;
        if (E.flags.y > 0.5) {
            let b = load_clamped(bent, p);
            if (b.w > COVERAGE_THRESHOLD) {
                axis = normalize_or(b.xyz, n);
            }
        }
        let d = normalize_or(to_world(axis), vec3<f32>(0.0, 1.0, 0.0));
        let irradiance = max(sh_weighted(d, cone_weights(a)), vec3<f32>(0.0));
        c = E.flags.z * irradiance / PI * intensity;
    }
    textureStore(out_color, p, display(c));
}
