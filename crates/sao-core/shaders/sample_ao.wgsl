// Pass 3: the SAO estimator. Reads the z pyramid (and, when enabled, a
// view-space normal buffer and the second depth layer's z pyramid); writes
// visibility A (R32Float) per texel of the working level L (0 = full
// resolution) and, when asked, the bent normal. The blur derives its depth
// key from the z pyramid, so none is stored.
// Working texel t stands for the full-resolution pixel C0 = source_pixel(t, L)
// whose depth it holds: s spiral taps in a disk of radius r' = projScale r / -z
// full-resolution pixels around C0, tap i read from mip
// m_i = clamp(floor(log2 h_i) - log2 q, L, max_mip).

// The normal comes from a normal buffer instead of neighbouring depths.
override USE_NORMAL_BUFFER: bool = false;
// Also accumulate and write the bent normal.
override BENT_NORMALS: bool = false;
// A second depth layer (the nearest surface at least Delta behind the first;
// its own z pyramid, built by the same point sample, so a texel of either
// pyramid comes from the same source pixel): every tap evaluates the
// estimator at the first layer's point and at the second layer's point behind
// it, and combines the two terms (sum or max, P.layer_sum).
override TWO_LAYERS: bool = false;

// Deinterleaved sampling (Bavoil 2014): each texel's spiral rotation comes
// from its place in a 4x4 block, not from a hash, and invocations are
// grouped by that place, so the lanes of a workgroup share one rotation and
// each tap reads neighbouring texels of one level (see `quad_of`).
override DEINTERLEAVED: bool = false;

// s, the spiral's tap count, fixed when the pipeline is built (one pipeline
// per count in use): the tap loop then has a constant trip count, which a
// driver can unroll, so each tap's table entry is read at a constant offset
// instead of a loop-indexed uniform array. 0: the count comes from the
// uniform block (P.samples) at run time.
override SAMPLES: i32 = 0;

// Tau is the number of spiral turns; the rotation phi is the reference's pixel
// hash, taken mod 2^16 so the angle is exact in f32. 10 / (2 pi):
const PHI_TURNS_PER_HASH: f32 = 1.5915494;
// Deinterleaved: sixteenths of a turn.
const BLOCK_ROTATIONS: f32 = 16.0;
const TWO_PI: f32 = 6.2831853;
// 0: the paper's estimator, 1: the reference's falloff estimator.
override ESTIMATOR: u32 = 1u;
const PAPER: u32 = 0u;
// The horizon estimator (cosine-weighted visibility per slice, Jimenez et
// al. 2016) instead of either sum; ESTIMATOR is then unused.
override HORIZON: bool = false;
// Steps per side of a slice (the horizon estimator); slices = ceil(s / (2 K)).
const HORIZON_STEPS: i32 = 3;
const PI: f32 = 3.14159265;
// The bent normal keeps at least this component along n and at most a unit
// tangential one, so it leans at most atan(1 / 0.25) = 76 degrees from n.
const BENT_MIN_COS: f32 = 0.25;

@group(0) @binding(1) var z_pyramid: texture_2d<f32>;
@group(0) @binding(2) var normals_in: texture_2d<f32>;
@group(0) @binding(3) var ao_out: texture_storage_2d<r32float, write>;
@group(0) @binding(4) var bent_out: texture_storage_2d<rgba16float, write>;

// The second layer's camera-space z at texel t of mip m. Only reached with
// TWO_LAYERS; this source's stub reads nothing, so one-layer pipelines bind
// nothing more. `sao_core::shaders::sample_ao_two_layers` swaps it for a read
// of the second layer's z pyramid at binding 5.
fn second_layer_z(t: vec2<i32>, m: i32) -> f32 {
    return SKY_Z;
}

// Temporal accumulation fused into this pass (`sao_core::shaders::
// sample_ao_temporal`): each texel's smoothed obscurance goes through
// `accumulate` (temporal_step.wgsl) and the visibility it returns is stored.
override TEMPORAL: bool = false;

// The temporal step. Only reached with TEMPORAL; this source's stub reads
// and writes nothing, so hosts without it bind nothing more.
// `sao_core::shaders::sample_ao_temporal` swaps it for temporal_step.wgsl and
// its history and motion bindings (6, 7, 8).
override MOTION_VECTORS: bool = false;
fn accumulate(t: vec2<i32>, z: f32, current: f32) -> f32 {
    return current;
}

// s: the pipeline's constant when it has one, else the uniform's.
fn taps_in_use() -> i32 {
    return select(P.samples, SAMPLES, SAMPLES > 0);
}

fn level() -> u32 {
    return u32(P.level);
}

// The spiral's rotation at working texel t, in turns (plus the temporal
// frame's). Hashed: the reference's pixel hash. Deinterleaved: 4 k + l
// sixteenths, k the texel's place in its 2x2 quad and l its quad's layer
// (place in the 2x2 block of quads), so a quad's four texels, which the 2x2
// smoothing averages, are a quarter turn apart and the four layers a
// sixteenth: each 4x4 block holds the 16 rotations once.
fn rotation_turns(t: vec2<i32>) -> f32 {
    if (DEINTERLEAVED) {
        let k = (t.x & 1) + 2 * (t.y & 1);
        let l = ((t.x >> 1u) & 1) + 2 * ((t.y >> 1u) & 1);
        return fract(f32(4 * k + l) / BLOCK_ROTATIONS + P.temporal_rotation);
    }
    let hash = u32((3 * t.x) ^ (t.y + t.x * t.y)) & 0xffffu;
    return fract(f32(hash) * PHI_TURNS_PER_HASH + P.temporal_rotation);
}

// Camera-space position of working texel t (its source pixel's centre) at depth z.
fn texel_pos(t: vec2<i32>, z: f32) -> vec3<f32> {
    return view_pos(vec2<f32>(source_pixel(t, level())) + 0.5, z);
}

// Depth of working texel q; SKY_Z outside the level (the load is clamped).
fn z_at(q: vec2<i32>) -> f32 {
    let size = work_size();
    let v = textureLoad(z_pyramid, clamp(q, vec2<i32>(0), size - 1), i32(level())).x;
    return select(SKY_Z, v, all(q >= vec2<i32>(0)) && all(q < size));
}

// Depth difference to a neighbour of depth zq (`z_at`); sky / outside loses.
fn neighbour_dz(zq: f32, z: f32) -> f32 {
    return select(zq - z, 3.0e38, is_sky(zq));
}

// The depths (`z_at`) of a texel's four neighbours: (+x, -x, +y, -y).
// Within a quad, two of them are the quad's own texels, which the caller
// already holds; it loads only the two outside.
alias Neighbours = vec4<f32>;

// Camera-space step to the neighbouring texel along an axis (forward minus
// here), from the side with the smaller depth difference (no black lines at
// silhouettes). Neighbours are placed at their own source pixels, so the step
// is exact at every level. Sky on both sides: a step in the image plane.
// `z_fwd`, `z_back`: the neighbours' depths at t + axis and t - axis.
fn tangent(t: vec2<i32>, axis: vec2<i32>, z: f32, c: vec3<f32>, z_fwd: f32, z_back: f32) -> vec3<f32> {
    let d_fwd = neighbour_dz(z_fwd, z);
    let d_back = neighbour_dz(z_back, z);
    let fwd = abs(d_fwd) <= abs(d_back);
    let d = select(d_back, d_fwd, fwd);
    let dz = select(d, 0.0, abs(d) > 1.0e38);
    let step = select(-axis, axis, fwd);
    let q = texel_pos(t + step, z + dz) - c;
    return select(-q, q, fwd);
}

fn safe_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    if (len2 > 1.0e-36) {
        return v * inverseSqrt(len2);
    }
    return fallback;
}

// The normal at working texel t (full-resolution pixel c0, position c),
// from the normal buffer or from the neighbours' depths `nb`.
fn surface_normal(t: vec2<i32>, c0: vec2<i32>, c: vec3<f32>, nb: Neighbours) -> vec3<f32> {
    let toward_eye = safe_normalize(-c, vec3<f32>(0.0, 0.0, 1.0));
    if (USE_NORMAL_BUFFER) {
        let dims = vec2<i32>(textureDimensions(normals_in));
        var n = textureLoad(normals_in, clamp(c0, vec2<i32>(0), dims - 1), 0).xyz;
        n = select(n, n * 2.0 - 1.0, P.normals_unorm > 0.5);
        // World-space buffers: rotated into view space (identity otherwise).
        n = (P.normal_to_view * vec4<f32>(n, 0.0)).xyz;
        return safe_normalize(n, toward_eye);
    }
    // Texel y grows downwards, so dy points to -y: cross(dy, dx) faces the eye.
    let dx = tangent(t, vec2<i32>(1, 0), c.z, c, nb.x, nb.y);
    let dy = tangent(t, vec2<i32>(0, 1), c.z, c, nb.z, nb.w);
    return safe_normalize(cross(dy, dx), toward_eye);
}


// What one texel's taps found: visibility before smoothing and the bent normal.
struct Occlusion {
    a: f32,
    bent: vec3<f32>,
}

// The bent normal from n and the occlusion-weighted sum of unit tap
// directions: the unoccluded directions' mean moves away from the occluders.
fn bend(n: vec3<f32>, occluded: vec3<f32>) -> vec3<f32> {
    let b = n - occluded;
    let along = dot(b, n);
    var across = b - along * n;
    let len2 = dot(across, across);
    if (len2 > 1.0) {
        across *= inverseSqrt(len2);
    }
    return normalize(across + max(along, BENT_MIN_COS) * n);
}

// The texel (xy) of mip m (z) a tap at full-resolution pixel q (in the
// image), h px from its centre, reads: m = clamp(floor(log2 h) - log2 q, L,
// max_mip). The caller passes the image size, log2 q, L and max_mip, read
// from the uniform once outside its tap loop.
fn tap_texel(q: vec2<i32>, h: f32, size: vec2<i32>, log_q: i32, lowest: i32, max_mip: i32) -> vec3<i32> {
    let m = u32(clamp(firstLeadingBit(i32(h)) - log_q, lowest, max_mip));
    // Level m is floor(size / 2^m) >= 1 texel on each side (host cap).
    let texel = min(q >> vec2<u32>(m), max((size >> vec2<u32>(m)) - 1, vec2<i32>(0)));
    return vec3<i32>(texel, i32(m));
}

// The camera-space point at the centre `pc` of the full-resolution pixel a
// texel was point-sampled from, at the texel's depth zq, so a tap's xy and z
// describe the same surface point. w = 1 on sky, where C's depth z stands in
// so every value stays finite.
fn texel_point(pc: vec2<f32>, zq: f32, z: f32) -> vec4<f32> {
    let sky = is_sky(zq);
    return vec4<f32>(view_pos(pc, select(zq, z, sky)), select(0.0, 1.0, sky));
}

// The point the tap's texel holds in the first layer (`second` false) or the
// second layer behind it.
fn layer_point(q: vec2<i32>, h: f32, z: f32, size: vec2<i32>, log_q: i32, lowest: i32, max_mip: i32, second: bool) -> vec4<f32> {
    let t = tap_texel(q, h, size, log_q, lowest, max_mip);
    let pc = vec2<f32>(source_pixel(t.xy, u32(t.z))) + 0.5;
    var zq: f32;
    if (second) {
        zq = second_layer_z(t.xy, t.z);
    } else {
        zq = textureLoad(z_pyramid, t.xy, t.z).x;
    }
    return texel_point(pc, zq, z);
}

// The point a horizon step at pixel offset `off` from C0 reads. The offset
// is rounded to the nearest pixel (not truncated like the spiral's), so a
// step of h >= 1 px never lands on C0 itself. w = 1 when the tap is sky or
// off the image (a clamped tap would not lie on the slice).
fn tap_point(c0: vec2<i32>, off: vec2<f32>, h: f32, z: f32, second: bool) -> vec4<f32> {
    let size = image_size();
    let q0 = c0 + vec2<i32>(floor(off + 0.5));
    let q = clamp(q0, vec2<i32>(0), size - 1);
    let p = layer_point(q, h, z, size, P.log2_q, i32(level()), P.max_mip, second);
    return vec4<f32>(p.xyz, select(p.w, 1.0, any(q != q0)));
}

// A horizon step's candidate: its elevation as the cosine from the
// projected normal (np_len its length), faded by the reference falloff and
// the thickness weight; 0 (open) on sky, off the image and at C itself. The
// point is lowered by the bias along n, so a plane never occludes itself.
fn horizon_candidate(tap: vec4<f32>, c: vec3<f32>, n: vec3<f32>, inv_r: f32, bias: f32, inv_t: f32, np_len: f32) -> f32 {
    let v = (tap.xyz - c) * inv_r - bias * n;
    let vv = dot(v, v);
    if (tap.w > 0.5 || vv < 1.0e-12) {
        return 0.0;
    }
    let f = max(1.0 - vv, 0.0);
    let w = f * f * f * clamp(2.0 - v.z * inv_t, 0.0, 1.0);
    return w * clamp(dot(v, n) * inverseSqrt(vv) / np_len, 0.0, 1.0);
}

// Twice the cosine-weighted measure of one slice side, from the view vector
// to its horizon angle h, for a projected normal at angle gamma: the
// integral of cos(theta - gamma) |sin theta| (Jimenez et al. 2016, eq. 10).
fn arc(h: f32, gamma: f32) -> f32 {
    return 0.25 * (cos(gamma) + 2.0 * h * sin(gamma) - cos(2.0 * h - gamma));
}

// The horizon estimator at C (camera space c, pixel c0, normal n): S slices
// of the disk, each marched K steps each way; the highest horizon on each
// side, each tap's elevation faded by the reference falloff (1 - |v|^2)^3
// and the thickness weight, bounds the visible arc, whose cosine-weighted
// measure is integrated in closed form. Returns (1 - visibility) and the
// bent normal.
fn horizon(t: vec2<i32>, c0: vec2<i32>, c: vec3<f32>, n: vec3<f32>, r_px: f32, bias: f32) -> Occlusion {
    let view = select(vec3<f32>(0.0, 0.0, 1.0), safe_normalize(-c, vec3<f32>(0.0, 0.0, 1.0)), P.perspective > 0.5);
    let inv_r = P.inv_radius;
    let inv_t = P.inv_thickness;
    let s = taps_in_use();
    let slices = (s + 2 * HORIZON_STEPS - 1) / (2 * HORIZON_STEPS);
    let rot = rotation_turns(t);
    let jitter = fract(rot * 7.0 + 0.5);
    var occluded = 0.0;
    var bent = vec3<f32>(0.0);
    var weight = 0.0;
    for (var j = 0; j < slices; j += 1) {
        let phi = PI * (f32(j) + rot) / f32(slices);
        let dir = vec2<f32>(cos(phi), sin(phi));
        // The slice plane holds the view ray through C and the image line along dir.
        let along = view_pos(vec2<f32>(c0) + 0.5 + dir, c.z) - c;
        let ortho = safe_normalize(along - dot(along, view) * view, vec3<f32>(1.0, 0.0, 0.0));
        let axis = cross(ortho, view);
        let np = n - axis * dot(n, axis);
        let np_len = length(np);
        if (np_len < 1.0e-6) {
            continue;
        }
        let cos_n = clamp(dot(np, view) / np_len, -1.0, 1.0);
        let gamma = select(-1.0, 1.0, dot(ortho, np) >= 0.0) * acos(cos_n);
        // Each side's horizon as the cosine of its angle from the projected
        // normal: 0 is the tangent plane (open), 1 the normal (half closed).
        // A tap's cosine is its direction's component along n over |np|,
        // exact for a tap in the slice plane, and never above the tangent
        // for a tap on the surface's plane even when its rounded pixel lies
        // off the slice's line.
        var cos_h = vec2<f32>(0.0);
        for (var side = 0; side < 2; side += 1) {
            let sgn = select(-1.0, 1.0, side == 0);
            for (var k = 0; k < HORIZON_STEPS; k += 1) {
                let h = max(r_px * (f32(k) + jitter) / f32(HORIZON_STEPS), 1.0);
                let tap = tap_point(c0, sgn * dir * h, h, c.z, false);
                var cand = horizon_candidate(tap, c, n, inv_r, bias, inv_t, np_len);
                if (TWO_LAYERS) {
                    // The hidden surface behind the step raises the horizon
                    // when it is higher than the visible one.
                    let tap2 = tap_point(c0, sgn * dir * h, h, c.z, true);
                    cand = max(cand, horizon_candidate(tap2, c, n, inv_r, bias, inv_t, np_len));
                }
                if (side == 0) {
                    cos_h.x = max(cos_h.x, cand);
                } else {
                    cos_h.y = max(cos_h.y, cand);
                }
            }
        }
        // Side 0 (+dir) is at positive angles from the view vector.
        let h0 = gamma + acos(cos_h.x);
        let h1 = gamma - acos(cos_h.y);
        // The open slice's measure is cos(gamma) + gamma sin(gamma), which
        // averages to 1 over all slices but not over a few: dividing by it
        // keeps an open plane at exactly 1 whatever its tilt.
        let full = np_len * (cos_n + gamma * sin(gamma));
        let visible = np_len * (arc(h0, gamma) + arc(h1, gamma));
        occluded += max(full - visible, 0.0);
        weight += full;
        if (BENT_NORMALS) {
            let mid = 0.5 * (h0 + h1);
            bent += np_len * (cos(mid) * view + sin(mid) * ortho);
        }
    }
    let o = select(0.0, occluded / weight, weight > 1.0e-6);
    return Occlusion(o, safe_normalize(bent, n));
}

// The estimator's term for a tap point (xyz camera space, w = 1 on sky) at C
// (c, normal n): .w = the term, .xyz = the term times the tap's unit
// direction (the bent normal's sum).
fn tap_term(tap_p: vec4<f32>, c: vec3<f32>, n: vec3<f32>, inv_r: f32, paper_bias: f32, ref_bias: f32, eps: f32, inv_t: f32) -> vec4<f32> {
    // Sky taps add nothing; they are masked arithmetically (no branch).
    let sky = tap_p.w > 0.5;
    let v = (tap_p.xyz - c) * inv_r;
    let vv = dot(v, v);
    let vn = dot(v, n);
    var term: f32;
    if (ESTIMATOR == PAPER) {
        term = max(0.0, vn - paper_bias) / (vv + eps);
    } else {
        let f = max(1.0 - vv, 0.0);
        term = f * f * f * max(vn - ref_bias, 0.0) / (vv + eps);
    }
    // Thickness: a tap more than t r in front of C (toward the camera)
    // is a thin surface that hides less; it fades out by 2 t r.
    term *= clamp(2.0 - v.z * inv_t, 0.0, 1.0);
    term = select(term, 0.0, sky);
    var toward = vec3<f32>(0.0);
    if (BENT_NORMALS) {
        // A term > 0 has vn > 0, so vv > 0 and the direction is defined.
        toward = term * v * inverseSqrt(max(vv, 1.0e-20));
    }
    return vec4<f32>(toward, term);
}

// Occlusion at a non-sky working texel t (depth z).
fn occlusion(t: vec2<i32>, z: f32, nb: Neighbours) -> Occlusion {
    let c0 = source_pixel(t, level());
    let c = view_pos(vec2<f32>(c0) + 0.5, z);
    let n = surface_normal(t, c0, c, nb);
    let r_px = disk_radius_px(z);
    if (r_px <= MIN_DISK_PX) {
        return Occlusion(finish(0.0, 0.0), n);
    }
    // Temporal accumulation turns the spiral and shifts its radii every
    // frame (both 0 without it).
    let phi = TWO_PI * rotation_turns(t);
    let rot = vec2<f32>(cos(phi), sin(phi));
    let size = image_size();
    let inv_r = P.inv_radius;
    // A stored depth may be off by dz_err (half the format's step); C and each
    // tap carry such an error (2 dz_err along v.n), and a normal built from two
    // depths tilts by up to 2 dz_err / (one pixel's footprint). Widen the bias
    // by both, in units of r.
    let dz_err = P.depth_error_a * z * z + P.depth_error_b * abs(z) + P.depth_error_c;
    var tilt = 0.0;
    if (!USE_NORMAL_BUFFER) {
        tilt = 2.0 * dz_err * P.proj_scale / mix(1.0, -z, P.perspective);
    }
    let precision_bias = 2.0 * dz_err * inv_r + tilt;
    let paper_bias = precision_bias - z * inv_r * P.bias;
    let ref_bias = precision_bias + P.bias;
    let eps = P.epsilon;
    let sigma = P.intensity;
    // Small-disk fade: r' <= 3 px gives 1, full strength one pixel later.
    let fade = clamp(r_px - MIN_DISK_PX, 0.0, 1.0);
    // A = max(0, 1 - sigma (1 - V))^k, V the cosine-weighted visibility.
    if (HORIZON) {
        let hz = horizon(t, c0, c, n, r_px, ref_bias);
        var bent = n;
        if (BENT_NORMALS) {
            bent = safe_normalize(mix(n, hz.bent, fade), n);
        }
        return Occlusion(finish(sigma * hz.a, fade), bent);
    }
    let s = taps_in_use();
    let log_q = P.log2_q;
    let max_mip = P.max_mip;
    let lowest = i32(level());
    let inv_t = P.inv_thickness;
    var sum = 0.0;
    var toward = vec3<f32>(0.0);
    for (var i = 0; i < s; i += 1) {
        let tap = P.taps[i];
        let dir = vec2<f32>(tap.x * rot.x - tap.y * rot.y, tap.x * rot.y + tap.y * rot.x);
        let h = (tap.z + P.temporal_shift) * r_px;
        let q = clamp(c0 + vec2<i32>(dir * h), vec2<i32>(0), size - 1);
        let texel = tap_texel(q, h, size, log_q, lowest, max_mip);
        let pc = vec2<f32>(source_pixel(texel.xy, u32(texel.z))) + 0.5;
        let tap_p = texel_point(pc, textureLoad(z_pyramid, texel.xy, texel.z).x, z);
        let t1 = tap_term(tap_p, c, n, inv_r, paper_bias, ref_bias, eps, inv_t);
        var term = t1.w;
        var toward_tap = t1.xyz;
        if (TWO_LAYERS) {
            // The second layer's point behind the tap (same pixel).
            let tap_p2 = texel_point(pc, second_layer_z(texel.xy, texel.z), z);
            let t2 = tap_term(tap_p2, c, n, inv_r, paper_bias, ref_bias, eps, inv_t);
            if (P.layer_sum > 0.5) {
                term = t1.w + t2.w;
                toward_tap = t1.xyz + t2.xyz;
            } else if (t2.w > t1.w) {
                term = t2.w;
                toward_tap = t2.xyz;
            }
        }
        sum += term;
        if (BENT_NORMALS) {
            toward += toward_tap;
        }
    }
    // Paper: A = max(0, 1 - 2 sigma / s * sum)^k; reference: max(0, 1 - 5 sigma / s * sum)^k.
    let scale = select(5.0, 2.0, ESTIMATOR == PAPER) * sigma / f32(s);
    var bent = n;
    if (BENT_NORMALS) {
        // At unit intensity: sigma is calibrated for visibility against the
        // truth; the bent normal's lean is not, and keeps the authors' scale.
        bent = bend(n, fade * (scale / max(sigma, 1.0e-6)) * toward);
    }
    return Occlusion(finish(scale * sum, fade), bent);
}

// Averages with a quad neighbour where depth is continuous and both are geometry.
fn pair(a: f32, za: f32, b: f32, zb: f32, thr: f32) -> f32 {
    return select(a, 0.5 * (a + b), !is_sky(za) && !is_sky(zb) && abs(zb - za) < thr);
}

// The quad invocation gid works on. Deinterleaved, the quads are split into
// four layers (every other quad in x and y) laid side by side: the dispatch
// is two layers wide and two high, its quadrant picks the layer and the
// place in it the quad, so neighbouring invocations take every other quad of
// one layer, and texel k of each has the same rotation. (-1, -1) past the
// last layer.
fn quad_of(gid: vec2<u32>) -> vec2<i32> {
    let g = vec2<i32>(gid);
    if (DEINTERLEAVED) {
        let quads = (work_size() + 1) / 2;
        let half = (quads + 1) / 2;
        let layer = g / max(half, vec2<i32>(1));
        if (any(layer > vec2<i32>(1))) {
            return vec2<i32>(-1);
        }
        return 2 * (g - layer * half) + layer;
    }
    return g;
}

// One invocation per aligned 2x2 quad of working texels (texel k of the
// quad at q0 + (k & 1, k >> 1)), so the quad smoothing is an exchange between
// its own values: no workgroup memory, no barrier.
@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let size = work_size();
    let quad = quad_of(gid.xy);
    let q0 = quad * 2;
    if (any(quad < vec2<i32>(0)) || any(q0 >= size)) {
        return;
    }
    var z: array<f32, 4>;
    var geometry = false;
    for (var k = 0; k < 4; k += 1) {
        z[k] = z_at(q0 + vec2<i32>(k & 1, k >> 1u));
        geometry = geometry || !is_sky(z[k]);
    }
    // An all-sky quad stores and leaves; llvmpipe skips the rest for a
    // SIMD group whose lanes have all left, so sky costs next to nothing.
    if (!geometry) {
        for (var k = 0; k < 4; k += 1) {
            let t = q0 + vec2<i32>(k & 1, k >> 1u);
            if (all(t < size)) {
                var a0 = finish(0.0, 0.0);
                if (TEMPORAL) {
                    a0 = accumulate(t, z[k], a0);
                }
                textureStore(ao_out, t, vec4<f32>(a0, 0.0, 0.0, 0.0));
                if (BENT_NORMALS) {
                    textureStore(bent_out, t, vec4<f32>(0.0, 0.0, 1.0, 0.0));
                }
            }
        }
        return;
    }
    var a: array<f32, 4>;
    var bent: array<vec3<f32>, 4>;
    for (var k = 0; k < 4; k += 1) {
        let kx = k & 1;
        let ky = k >> 1u;
        let t = q0 + vec2<i32>(kx, ky);
        var occ = Occlusion(finish(0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
        if (!is_sky(z[k])) {
            // The x partner (k ^ 1) is one x neighbour and the y partner
            // (k ^ 2) one y neighbour; the other two lie outside the quad.
            var nb = Neighbours(SKY_Z);
            if (!USE_NORMAL_BUFFER) {
                let x_out = z_at(t + vec2<i32>(2 * kx - 1, 0));
                let y_out = z_at(t + vec2<i32>(0, 2 * ky - 1));
                let x_in = z[k ^ 1];
                let y_in = z[k ^ 2];
                nb = select(
                    Neighbours(x_out, x_in, y_out, y_in),
                    Neighbours(x_in, x_out, y_in, y_out),
                    vec4<bool>(kx == 0, kx == 0, ky == 0, ky == 0),
                );
            }
            occ = occlusion(t, z[k], nb);
        }
        a[k] = occ.a;
        bent[k] = occ.bent;
    }
    // 2x2 depth-aware smoothing, the compute form of the paper's quad trick
    // A -= dA/dx * ((x & 1) - 0.5), then the same in y on the x-smoothed
    // values: texel k pairs with k ^ 1 in x; its y partner k ^ 2 was
    // x-smoothed with k ^ 3. Outside texels are sky, so they never pair.
    let thr = P.quad_dz;
    for (var k = 0; k < 4; k += 1) {
        let t = q0 + vec2<i32>(k & 1, k >> 1u);
        if (any(t >= size)) {
            continue;
        }
        let a_self = pair(a[k], z[k], a[k ^ 1], z[k ^ 1], thr);
        let a_other = pair(a[k ^ 2], z[k ^ 2], a[k ^ 3], z[k ^ 3], thr);
        var smoothed = pair(a_self, z[k], a_other, z[k ^ 2], thr);
        if (TEMPORAL) {
            smoothed = accumulate(t, z[k], smoothed);
        }
        textureStore(ao_out, t, vec4<f32>(smoothed, 0.0, 0.0, 0.0));
        if (BENT_NORMALS) {
            textureStore(bent_out, t, vec4<f32>(bent[k], select(1.0, 0.0, is_sky(z[k]))));
        }
    }
}
