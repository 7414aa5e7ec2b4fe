// Pass 4: one axis of the separable depth-aware (bilateral) reconstruction.
// Reads visibility (R32Float) and the working level of the z pyramid, whose
// depth gives each tap's key (`blur_key`), and writes the blurred visibility;
// with bent normals on, blurs them with the same weights. Runs on the working
// level (full, half or quarter resolution). Sky (key = 1) passes through
// untouched. Taking the key from the pyramid rather than storing it beside
// the visibility halves the chain's targets (4 B a texel, not 8).
// Every tap is a plain clamped textureLoad: staging the row in workgroup
// memory behind a barrier cost 2.8x more on llvmpipe (141 vs 51 ms a pass at
// 1080p) and saves little on GPUs, whose texture caches serve the overlap.

// 0: horizontal, 1: vertical.
override AXIS: u32 = 0u;
// Taps on each side, R (the same as the uniform's counts2.x): a constant trip
// count lets the compiler unroll the tap loop.
override BLUR_RADIUS: i32 = 2;
// Also blur the bent normals.
override BENT_NORMALS: bool = false;

// The reference's edge term: weight *= max(0, 1 - EDGE_SHARPNESS * 2000 * |dkey|).
const KEY_SCALE: f32 = 2000.0;
// Base weight every in-edge tap gets on top of its Gaussian weight (reference).
const TAP_FLOOR: f32 = 0.3;
// Key given to a tap outside the level: such taps get weight 0.
const OUTSIDE: f32 = 2.0;

@group(0) @binding(1) var ao_src: texture_2d<f32>;
@group(0) @binding(2) var ao_dst: texture_storage_2d<r32float, write>;
@group(0) @binding(3) var bent_src: texture_2d<f32>;
@group(0) @binding(4) var bent_dst: texture_storage_2d<rgba16float, write>;
// The z pyramid's working level alone (a one-level view).
@group(0) @binding(5) var z_work: texture_2d<f32>;


// A bent normal; taps outside the level have weight 0, the clamp only keeps
// the load inside.
fn load_bent(q: vec2<i32>, size: vec2<i32>) -> vec4<f32> {
    return textureLoad(bent_src, clamp(q, vec2<i32>(0), size - 1), 0);
}

fn gauss(k: i32) -> f32 {
    return P.blur_weights[k >> 2u][k & 3];
}

// (visibility, key) of texel q; a texel outside the level gets key OUTSIDE.
fn load_ao(q: vec2<i32>, size: vec2<i32>) -> vec2<f32> {
    let c = clamp(q, vec2<i32>(0), size - 1);
    let a = textureLoad(ao_src, c, 0).x;
    let key = blur_key(textureLoad(z_work, c, 0).x);
    return vec2<f32>(a, select(OUTSIDE, key, all(q >= vec2<i32>(0)) && all(q < size)));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let size = work_size();
    let axis = select(vec2<i32>(1, 0), vec2<i32>(0, 1), AXIS == 1u);
    let stride = P.blur_stride;
    let p = vec2<i32>(gid.xy);
    if (any(p >= size)) {
        return;
    }
    let centre = load_ao(p, size);
    let key0 = centre.y;
    if (key0 >= 1.0) {
        textureStore(ao_dst, p, vec4<f32>(centre.x, 0.0, 0.0, 0.0));
        if (BENT_NORMALS) {
            textureStore(bent_dst, p, load_bent(p, size));
        }
        return;
    }
    let g0 = gauss(0);
    var sum = centre.x * g0;
    var total = g0;
    var bent = vec3<f32>(0.0);
    if (BENT_NORMALS) {
        bent = g0 * load_bent(p, size).xyz;
    }
    let sharp = P.edge_sharpness * KEY_SCALE;
    for (var k = 1; k <= BLUR_RADIUS; k += 1) {
        let g = TAP_FLOOR + gauss(k);
        let off = axis * (k * stride);
        let lo = load_ao(p - off, size);
        let hi = load_ao(p + off, size);
        let w_lo = select(g * max(0.0, 1.0 - sharp * abs(lo.y - key0)), 0.0, lo.y > 1.5);
        let w_hi = select(g * max(0.0, 1.0 - sharp * abs(hi.y - key0)), 0.0, hi.y > 1.5);
        sum += lo.x * w_lo + hi.x * w_hi;
        total += w_lo + w_hi;
        if (BENT_NORMALS) {
            bent += w_lo * load_bent(p - off, size).xyz + w_hi * load_bent(p + off, size).xyz;
        }
    }
    if (BENT_NORMALS) {
        // Opposite unit normals could cancel exactly: keep the centre's then.
        let centre_bent = load_bent(p, size);
        let len2 = dot(bent, bent);
        let b = select(centre_bent.xyz, bent * inverseSqrt(max(len2, 1.0e-30)), len2 > 1.0e-12);
        textureStore(bent_dst, p, vec4<f32>(b, centre_bent.w));
    }
    // total >= g0 > 0, so this never divides by zero.
    textureStore(ao_dst, p, vec4<f32>(clamp(sum / total, 0.0, 1.0), 0.0, 0.0, 0.0));
}
