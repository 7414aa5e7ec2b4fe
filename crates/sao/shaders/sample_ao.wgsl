// Pass 3: the SAO estimator. Reads the z pyramid (and, when enabled, a
// view-space normal buffer); writes (visibility A, blur key) per pixel.
// s spiral taps in a screen-space disk of radius r' = projScale * r / -z,
// tap i read from mip m_i = clamp(floor(log2 h_i) - log2 q, 0, max_mip).

// The normal comes from a normal buffer instead of neighbouring depths.
override USE_NORMAL_BUFFER: bool = false;

// Disks smaller than this many pixels give A = 1; A fades in over the next pixel.
const MIN_DISK_PX: f32 = 3.0;
// Tau is the number of spiral turns; the rotation phi is the reference's pixel
// hash, taken mod 2^16 so the angle is exact in f32. 10 / (2 pi):
const PHI_TURNS_PER_HASH: f32 = 1.5915494;
const TWO_PI: f32 = 6.2831853;
// 0: the paper's estimator, 1: the reference's falloff estimator.
override ESTIMATOR: u32 = 1u;
const PAPER: u32 = 0u;

@group(0) @binding(1) var z_pyramid: texture_2d<f32>;
@group(0) @binding(2) var normals_in: texture_2d<f32>;
@group(0) @binding(3) var ao_out: texture_storage_2d<rg32float, write>;

// The mip-0 pixel whose depth the mip pass copied into `texel` of level m.
// Unrolling the pass's pick (2x + ((y & 1) ^ 1), 2y + ((x & 1) ^ 1)) m times
// appends m bits that alternate between two values fixed by the texel's
// parities: x0 = x << m + (1 - py) E + px O, y0 = y << m + (1 - px) E + py O,
// with E = floor(2^(m+1) / 3) and O = 2^m - 1 - E, the m-bit patterns
// 1010... and 0101.... The pick never clamps because the host caps the
// pyramid at log2 of the smaller image side (every level >= 2 texels wide).
fn source_pixel(texel: vec2<i32>, m: u32) -> vec2<i32> {
    let e = i32((0xaaaaaaaau >> (31u - m)) >> 1u);
    let o = i32((0x55555555u >> (31u - m)) >> 1u);
    let px = texel.x & 1;
    let py = texel.y & 1;
    return vec2<i32>((texel.x << m) + (1 - py) * e + px * o, (texel.y << m) + (1 - px) * e + py * o);
}

fn load_z(p: vec2<i32>, m: i32) -> f32 {
    let dims = vec2<i32>(textureDimensions(z_pyramid, m));
    return textureLoad(z_pyramid, clamp(p, vec2<i32>(0), dims - 1), m).x;
}

// The workgroup's 8x8 pixels plus a 1-pixel apron of mip-0 depth; texels
// outside the image hold SKY_Z. Index (ly + 1) * 10 + (lx + 1).
var<workgroup> tile_z: array<f32, 100>;
// Visibility before smoothing, for the 2x2 quad exchange.
var<workgroup> tile_a: array<f32, 64>;

fn tile_at(l: vec2<i32>) -> f32 {
    return tile_z[(l.y + 1) * 10 + l.x + 1];
}

// Depth difference to the neighbour at local `l + dir`; sky / outside loses.
fn neighbour_dz(l: vec2<i32>, dir: vec2<i32>, z: f32) -> f32 {
    let zq = tile_at(l + dir);
    return select(zq - z, 3.0e38, is_sky(zq));
}

// Camera-space step to one neighbour along an axis, picking the side with the
// smaller depth difference (no black lines at silhouettes).
fn tangent(p: vec2<i32>, l: vec2<i32>, axis: vec2<i32>, z: f32) -> vec3<f32> {
    let d_fwd = neighbour_dz(l, axis, z);
    let d_back = neighbour_dz(l, -axis, z);
    let fwd = abs(d_fwd) <= abs(d_back);
    var dz = select(-d_back, d_fwd, fwd);
    if (abs(dz) > 1.0e38) {
        dz = 0.0;
    }
    let pc = vec2<f32>(p) + 0.5;
    let step = vec2<f32>(axis);
    // Both forms are "position one pixel forward minus position here".
    let here = view_pos(pc, z);
    return select(here - view_pos(pc - step, z - dz), view_pos(pc + step, z + dz) - here, fwd);
}

fn safe_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    if (len2 > 1.0e-36) {
        return v * inverseSqrt(len2);
    }
    return fallback;
}

fn surface_normal(p: vec2<i32>, l: vec2<i32>, c: vec3<f32>) -> vec3<f32> {
    let toward_eye = safe_normalize(-c, vec3<f32>(0.0, 0.0, 1.0));
    if (USE_NORMAL_BUFFER) {
        let dims = vec2<i32>(textureDimensions(normals_in));
        var n = textureLoad(normals_in, clamp(p, vec2<i32>(0), dims - 1), 0).xyz;
        n = select(n, n * 2.0 - 1.0, P.blur.y > 0.5);
        return safe_normalize(n, toward_eye);
    }
    // Pixel y grows downwards, so dy points to -y: cross(dy, dx) faces the eye.
    let dx = tangent(p, l, vec2<i32>(1, 0), c.z);
    let dy = tangent(p, l, vec2<i32>(0, 1), c.z);
    return safe_normalize(cross(dy, dx), toward_eye);
}

fn disk_radius_px(z: f32) -> f32 {
    let r_px = P.camera.x * P.ao.x / mix(1.0, -z, P.camera.y);
    return min(r_px, P.blur.z);
}

// Visibility at a non-sky pixel, before the 2x2 smoothing.
fn visibility(p: vec2<i32>, l: vec2<i32>, z: f32) -> f32 {
    let r_px = disk_radius_px(z);
    if (r_px <= MIN_DISK_PX) {
        return 1.0;
    }
    let c = view_pos(vec2<f32>(p) + 0.5, z);
    let n = surface_normal(p, l, c);
    let hash = u32((3 * p.x) ^ (p.y + p.x * p.y)) & 0xffffu;
    let phi = TWO_PI * fract(f32(hash) * PHI_TURNS_PER_HASH);
    let rot = vec2<f32>(cos(phi), sin(phi));
    let size = image_size();
    let inv_r = P.ao.y;
    // A stored depth may be off by dz_err (half the format's step); C and each
    // tap carry such an error (2 dz_err along v.n), and a normal built from two
    // depths tilts by up to 2 dz_err / (one pixel's footprint). Widen the bias
    // by both, in units of r.
    let dz_err = P.camera.z * z * z + P.camera.w * abs(z) + P.blur.w;
    var tilt = 0.0;
    if (!USE_NORMAL_BUFFER) {
        tilt = 2.0 * dz_err * P.camera.x / mix(1.0, -z, P.camera.y);
    }
    let precision_bias = 2.0 * dz_err * inv_r + tilt;
    let paper_bias = precision_bias - z * inv_r * P.ao.w;
    let ref_bias = precision_bias + P.ao.w;
    let eps = P.ao2.x;
    let s = P.counts.x;
    let log_q = P.counts.y;
    let max_mip = P.counts.z;
    var sum = 0.0;
    for (var i = 0; i < s; i += 1) {
        let t = P.taps[i];
        let dir = vec2<f32>(t.x * rot.x - t.y * rot.y, t.x * rot.y + t.y * rot.x);
        let h = t.z * r_px;
        let q = clamp(p + vec2<i32>(dir * h), vec2<i32>(0), size - 1);
        let m = u32(clamp(firstLeadingBit(i32(h)) - log_q, 0, max_mip));
        // Level m is floor(size / 2^m) >= 2 texels on each side (host cap).
        let texel = min(q >> vec2<u32>(m), (size >> vec2<u32>(m)) - 1);
        let zq = textureLoad(z_pyramid, texel, i32(m)).x;
        // Sky taps add nothing; they are masked arithmetically (no branch in the
        // loop), with C's depth standing in so every value stays finite.
        let sky = is_sky(zq);
        // Reconstruct at the full-resolution pixel this texel was point-sampled
        // from, so the tap's xy and z describe the same surface point.
        let v = (view_pos(vec2<f32>(source_pixel(texel, m)) + 0.5, select(zq, z, sky)) - c) * inv_r;
        let vv = dot(v, v);
        let vn = dot(v, n);
        var term: f32;
        if (ESTIMATOR == PAPER) {
            term = max(0.0, vn - paper_bias) / (vv + eps);
        } else {
            let f = max(1.0 - vv, 0.0);
            term = f * f * f * max(vn - ref_bias, 0.0) / (vv + eps);
        }
        sum += select(term, 0.0, sky);
    }
    let sigma = P.ao.z;
    // Paper: A = max(0, 1 - 2 sigma / s * sum)^k; reference: max(0, 1 - 5 sigma / s * sum)^k.
    let scale = select(5.0, 2.0, ESTIMATOR == PAPER) * sigma / f32(s);
    let base = max(0.0, 1.0 - scale * sum);
    var a = base;
    // pow(0, k) would go through log2(0): keep it out of the builtin.
    if (P.ao2.y != 1.0 && base > 0.0) {
        a = pow(base, P.ao2.y);
    }
    // Small-disk fade: r' <= 3 px gives 1, full strength one pixel later.
    return mix(1.0, clamp(a, 0.0, 1.0), clamp(r_px - MIN_DISK_PX, 0.0, 1.0));
}

// Averages with a quad neighbour where depth is continuous and both are geometry.
fn pair(a: f32, za: f32, b: f32, zb: f32, thr: f32) -> f32 {
    return select(a, 0.5 * (a + b), !is_sky(za) && !is_sky(zb) && abs(zb - za) < thr);
}

@compute @workgroup_size(8, 8)
fn main(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let size = image_size();
    let origin = vec2<i32>(wid.xy) * 8 - 1;
    for (var j = i32(li); j < 100; j += 64) {
        let q = origin + vec2<i32>(j % 10, j / 10);
        var zq = SKY_Z;
        if (all(q >= vec2<i32>(0)) && all(q < size)) {
            zq = textureLoad(z_pyramid, q, 0).x;
        }
        tile_z[j] = zq;
    }
    workgroupBarrier();

    let p = vec2<i32>(gid.xy);
    let l = vec2<i32>(lid.xy);
    let inside = all(p < size);
    let z = tile_at(l);
    var a = 1.0;
    if (inside && !is_sky(z)) {
        a = visibility(p, l, z);
    }

    // 2x2 depth-aware smoothing, the compute form of the paper's quad trick
    // A -= dA/dx * ((x & 1) - 0.5), then the same in y on the x-smoothed
    // values. One exchange of raw A suffices: the y partner's x-smoothed value
    // needs only it and the diagonal pixel. Outside texels are sky, so they
    // never pair.
    tile_a[li] = a;
    workgroupBarrier();
    let thr = P.ao2.z;
    let lx = l ^ vec2<i32>(1, 0);
    let ly = l ^ vec2<i32>(0, 1);
    let ld = l ^ vec2<i32>(1, 1);
    let a_y = tile_a[u32(ly.y * 8 + ly.x)];
    let a_self = pair(a, z, tile_a[u32(lx.y * 8 + lx.x)], tile_at(lx), thr);
    let a_other = pair(a_y, tile_at(ly), tile_a[u32(ld.y * 8 + ld.x)], tile_at(ld), thr);
    a = pair(a_self, z, a_other, tile_at(ly), thr);

    if (inside) {
        let key = clamp(z / P.ao2.w, 0.0, 1.0);
        textureStore(ao_out, p, vec4<f32>(a, key, 0.0, 0.0));
    }
}
