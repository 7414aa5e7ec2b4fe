// Pass 4: one axis of the separable depth-aware (bilateral) reconstruction.
// Reads (visibility, key) and writes (blurred visibility, the same key), so the
// second axis still sees the key; with bent normals on, blurs them with the
// same weights. Runs on the working level (full, half or quarter resolution).
// Sky (key = 1) passes through untouched.
// Each workgroup covers CROSS runs of RUN pixels along the axis; it loads the
// runs and their aprons (R * stride texels each side) once into workgroup
// memory, so every texel is fetched about once instead of 2R + 1 times.

// 0: horizontal, 1: vertical.
override AXIS: u32 = 0u;
// Pixels per run along the axis, and runs side by side (workgroup = RUN x CROSS).
override RUN: u32 = 64u;
override CROSS: u32 = 1u;
override WG_X: u32 = 64u;
override WG_Y: u32 = 1u;
// Also blur the bent normals (read with textureLoad, not staged).
override BENT_NORMALS: bool = false;

// Largest apron, R * stride (validated on the host).
const MAX_REACH: i32 = 64;
// Tile row length for the longest run (64) plus both aprons.
const TILE_ROW: i32 = 192;
// The reference's edge term: weight *= max(0, 1 - EDGE_SHARPNESS * 2000 * |dkey|).
const KEY_SCALE: f32 = 2000.0;
// Base weight every in-edge tap gets on top of its Gaussian weight (reference).
const TAP_FLOOR: f32 = 0.3;
// Key of an apron texel outside the image: such taps are skipped.
const OUTSIDE: f32 = 2.0;

@group(0) @binding(1) var ao_src: texture_2d<f32>;
@group(0) @binding(2) var ao_dst: texture_storage_2d<rg32float, write>;
@group(0) @binding(3) var bent_src: texture_2d<f32>;
@group(0) @binding(4) var bent_dst: texture_storage_2d<rgba16float, write>;

// 1536 = TILE_ROW * 8 runs: enough for 64 x 1 and 32 x 8 workgroups (12 KB).
var<workgroup> tile: array<vec2<f32>, 1536>;

// A bent normal; taps outside the level have weight 0, the clamp only keeps
// the load inside.
fn load_bent(q: vec2<i32>, size: vec2<i32>) -> vec4<f32> {
    return textureLoad(bent_src, clamp(q, vec2<i32>(0), size - 1), 0);
}

fn gauss(k: i32) -> f32 {
    return P.blur_weights[k >> 2u][k & 3];
}

@compute @workgroup_size(WG_X, WG_Y)
fn main(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_id) lid: vec3<u32>,
) {
    let size = work_size();
    let vertical = AXIS == 1u;
    let axis = select(vec2<i32>(1, 0), vec2<i32>(0, 1), vertical);
    let cross_axis = vec2<i32>(1, 1) - axis;
    let stride = P.counts2.y;
    let reach = min(P.counts2.x * stride, MAX_REACH);
    let run = i32(RUN);
    // Position of this invocation along the axis within its run, and which run.
    let a = i32(select(lid.x, lid.y, vertical));
    let c = i32(select(lid.y, lid.x, vertical));
    let run_start = vec2<i32>(wid.xy) * (axis * run + cross_axis * i32(CROSS)) + cross_axis * c;
    let base = c * TILE_ROW;
    for (var j = a; j < run + 2 * reach; j += run) {
        let q = run_start + axis * (j - reach);
        var texel = vec2<f32>(1.0, OUTSIDE);
        if (all(q >= vec2<i32>(0)) && all(q < size)) {
            texel = textureLoad(ao_src, q, 0).xy;
        }
        tile[base + j] = texel;
    }
    workgroupBarrier();

    let p = vec2<i32>(gid.xy);
    if (any(p >= size)) {
        return;
    }
    let me = base + a + reach;
    let centre = tile[me];
    let key0 = centre.y;
    if (key0 >= 1.0) {
        textureStore(ao_dst, p, vec4<f32>(centre, 0.0, 0.0));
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
    let sharp = P.blur.x * KEY_SCALE;
    for (var k = 1; k <= P.counts2.x; k += 1) {
        let g = TAP_FLOOR + gauss(k);
        let lo = tile[me - k * stride];
        let hi = tile[me + k * stride];
        let w_lo = select(g * max(0.0, 1.0 - sharp * abs(lo.y - key0)), 0.0, lo.y > 1.5);
        let w_hi = select(g * max(0.0, 1.0 - sharp * abs(hi.y - key0)), 0.0, hi.y > 1.5);
        sum += lo.x * w_lo + hi.x * w_hi;
        total += w_lo + w_hi;
        if (BENT_NORMALS) {
            let off = axis * (k * stride);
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
    textureStore(ao_dst, p, vec4<f32>(clamp(sum / total, 0.0, 1.0), key0, 0.0, 0.0));
}
