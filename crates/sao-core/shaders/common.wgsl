// Shared by every SAO pass: the uniform block and the helpers that turn a
// linear-depth texel into a camera-space position. Prepended to each pass's
// own file by the Rust side; it validates on its own too.

// Camera-space z written for sky pixels: finite, far behind any real geometry.
const SKY_Z: f32 = -1.0e30;
// Real geometry is clamped to |z| <= Z_MAX, so `is_sky` cannot misfire.
const Z_MAX: f32 = 1.0e29;

// The uniform block, field for field `GpuParams` in uniforms.rs (which
// documents each field; a unit test checks names and offsets with naga).
// Lengths are world units; flags are 0.0 or 1.0.
struct Params {
    near: f32,              // n
    near_over_far: f32,     // n / f (0: infinite far plane)
    far_minus_near: f32,    // f - n
    reversed_z: f32,        // 1 if reversed-Z
    // Camera-space xy of a pixel centre p: (p * proj_info.xy + proj_info.zw) * s,
    // with s = -z for a perspective camera and s = 1 for an orthographic one.
    proj_info: vec4<f32>,
    proj_scale: f32,        // pixels per world unit at unit depth (per unit if ortho)
    perspective: f32,       // 1 perspective, 0 orthographic
    // Stored-depth error model dz(z) = a z^2 + b |z| + c.
    depth_error_a: f32,
    depth_error_b: f32,
    depth_error_c: f32,
    radius: f32,            // r
    inv_radius: f32,        // 1 / r
    intensity: f32,         // sigma
    bias: f32,              // beta
    epsilon: f32,           // epsilon, a fraction of r^2
    contrast: f32,          // k
    quad_dz: f32,           // 2x2 quad smoothing depth threshold
    key_far: f32,           // camera-space z (negative) where the blur key reaches 1
    edge_sharpness: f32,
    normals_unorm: f32,     // 1: the normal buffer stores n * 0.5 + 0.5
    max_disk_px: f32,       // largest disk radius, pixels
    inv_thickness: f32,     // 1 / thickness in units of r (0: infinitely thick)
    samples: i32,           // s
    log2_q: i32,            // log2 q
    max_mip: i32,           // highest pyramid level
    blur_stride: i32,
    level: i32,             // pyramid level L sampling and the blur run on
    image_size: vec2<i32>,  // full resolution (the depth input's)
    work_size: vec2<i32>,   // level L's size
    // Temporal accumulation (all 0 when off): this frame's spiral rotation
    // (turns), its radius shift (alpha, within +-0.5 / s), 1 to ignore the
    // history this frame, the cap N on accumulated frames.
    temporal_rotation: f32,
    temporal_shift: f32,
    temporal_reset: f32,
    temporal_cap: f32,
    // The disocclusion test's relative and absolute (world units) depth tolerance.
    reject_rel: f32,
    reject_abs: f32,
    // Motion vectors (when given): previous uv = uv - motion.xy * motion_scale.
    motion_scale: vec2<f32>,
    // Two depth layers: 1 adds a tap's two terms, 0 takes the larger.
    layer_sum: f32,
    _pad_layers: f32,
    // Current camera space to the previous frame's camera space.
    reprojection: mat4x4<f32>,
    // The normal buffer's space to camera space: the identity for view-space
    // normals, the inverse transpose of the world-to-view rotation for
    // world-space ones (w column and row unused).
    normal_to_view: mat4x4<f32>,
    // Normalised Gaussian weights g[0..16), four per vec4.
    blur_weights: array<vec4<f32>, 4>,
    // Spiral taps at phi = 0: xy = unit direction, z = alpha = (i + 0.5) / s.
    taps: array<vec4<f32>, 99>,
}

@group(0) @binding(0) var<uniform> P: Params;

fn is_sky(z: f32) -> bool {
    return z <= 0.5 * SKY_Z;
}

// The bilateral blur's depth key of camera-space z: z / key_far in [0, 1],
// 1 for sky and beyond key_far (where the blur leaves the texel untouched).
// z is clamped to [key_far, 0] before the division (key_far < 0, finite), so
// no z (sky's -1e30 over a tiny key_far included) can overflow it.
fn blur_key(z: f32) -> f32 {
    return clamp(z, P.key_far, 0.0) / P.key_far;
}

// Full-resolution size (the depth input's).
fn image_size() -> vec2<i32> {
    return P.image_size;
}

// Size of the level sampling and the blur run on.
fn work_size() -> vec2<i32> {
    return P.work_size;
}

// The mip-0 pixel whose depth the mip pass copied into `texel` of level m.
// Unrolling the pass's pick (2x + ((y & 1) ^ 1), 2y + ((x & 1) ^ 1)) m times
// appends m bits that alternate between two values fixed by the texel's
// parities: x0 = x << m + (1 - py) E + px O, y0 = y << m + (1 - px) E + py O,
// with E = floor(2^(m+1) / 3) and O = 2^m - 1 - E, the m-bit patterns
// 1010... and 0101.... The pick never clamps because the host caps the
// pyramid at log2 of the smaller image side. m = 0 gives the texel itself.
fn source_pixel(texel: vec2<i32>, m: u32) -> vec2<i32> {
    let e = i32((0xaaaaaaaau >> (31u - m)) >> 1u);
    let o = i32((0x55555555u >> (31u - m)) >> 1u);
    let px = texel.x & 1;
    let py = texel.y & 1;
    return vec2<i32>((texel.x << m) + (1 - py) * e + px * o, (texel.y << m) + (1 - px) * e + py * o);
}

// Camera-space position of the point at pixel centre `pc` (pixels, y down) and depth z.
fn view_pos(pc: vec2<f32>, z: f32) -> vec3<f32> {
    let s = mix(1.0, -z, P.perspective);
    return vec3<f32>((pc * P.proj_info.xy + P.proj_info.zw) * s, z);
}

// Disks smaller than this many pixels give A = 1; A fades in over the next pixel.
const MIN_DISK_PX: f32 = 3.0;

// The disk's radius in pixels at camera-space depth z, capped at the largest
// disk the host allows.
fn disk_radius_px(z: f32) -> f32 {
    let r_px = P.proj_scale * P.radius / mix(1.0, -z, P.perspective);
    return min(r_px, P.max_disk_px);
}

// The small-disk fade at depth z: 0 up to MIN_DISK_PX, 1 one pixel later.
fn disk_fade(z: f32) -> f32 {
    return clamp(disk_radius_px(z) - MIN_DISK_PX, 0.0, 1.0);
}

// Visibility from the clamped base `max(0, 1 - ...)`: the contrast k, then
// the small-disk fade (0: A = 1).
fn faded(base: f32, fade: f32) -> f32 {
    var a = base;
    // pow(0, k) would go through log2(0): keep it out of the builtin.
    if (P.contrast != 1.0 && base > 0.0) {
        a = pow(base, P.contrast);
    }
    return mix(1.0, clamp(a, 0.0, 1.0), fade);
}

// The sampling pass's output for obscurance o (the estimator's sum, scaled:
// A = max(0, 1 - o)^k before the small-disk fade): visibility A, or o itself
// when temporal accumulation is on (P.temporal_cap > 0), which averages o over
// frames and applies the same mapping after, so the average is of the
// linear quantity (averaging A would be biased where max(0, .) clips).
fn finish(o: f32, fade: f32) -> f32 {
    if (P.temporal_cap > 0.0) {
        return o;
    }
    return faded(max(0.0, 1.0 - o), fade);
}
