// Pass 5 (half and quarter resolution only): the joint bilateral upsample.
// Reads mip 0 of the z pyramid, the (visibility, key) of the working level L
// and, with bent normals on, its bent normals; writes the full-resolution
// (visibility, key) and bent normals. A working texel's depth is read back
// from its key (key = z / z_key_far, clamped at 1 where the disk is under a
// pixel and A is 1 anyway), so the pass makes one z fetch per pixel, not five.
// One thread per working texel t writes the pixels of its block
// [t 2^L, (t + 1) 2^L) (the last texel of a row or column also takes the
// pixels an odd size leaves over), from the 3x3 texels around t loaded once:
// a half-resolution pixel costs about 3 fetches instead of 5, a quarter one 1.6.
// Each pixel blends the four nearest working texels with bilinear weights
// times a depth weight that reaches 0 at a tolerance, so visibility never
// crosses a depth edge; when all four lie across an edge, the texel nearest in
// depth is taken alone. Texel t of level L covers pixels [t 2^L, (t + 1) 2^L)
// in the fixed 2^L scale, so odd sizes do not drift: the last pixels of an odd
// side reuse the last texel.

override BENT_NORMALS: bool = false;

// Depth tolerance per full-resolution pixel between the samples, as a fraction
// of |z| (taps of level L lie up to 2^L pixels away on a slope), on top of the
// quad-smoothing threshold (a fraction of r).
const DEPTH_TOLERANCE_PER_PX: f32 = 0.01;
// Below this total weight every tap is across an edge.
const MIN_WEIGHT: f32 = 1.0e-6;

@group(0) @binding(1) var z_pyramid: texture_2d<f32>;
@group(0) @binding(2) var ao_low: texture_2d<f32>;
@group(0) @binding(3) var bent_low: texture_2d<f32>;
@group(0) @binding(4) var ao_out: texture_storage_2d<rg32float, write>;
@group(0) @binding(5) var bent_out: texture_storage_2d<rgba16float, write>;

// The 3x3 working texels around the thread's texel, and their bent normals.
var<private> low: array<vec2<f32>, 9>;
var<private> low_bent: array<vec3<f32>, 9>;

// Writes full-resolution pixel p from the texels loaded around `centre`.
fn upsample(p: vec2<i32>, centre: vec2<i32>, last: vec2<i32>, scale: f32) {
    let z = textureLoad(z_pyramid, clamp(p, vec2<i32>(0), image_size() - 1), 0).x;
    if (is_sky(z)) {
        textureStore(ao_out, p, vec4<f32>(1.0, 1.0, 0.0, 0.0));
        if (BENT_NORMALS) {
            textureStore(bent_out, p, vec4<f32>(0.0, 0.0, 1.0, 0.0));
        }
        return;
    }
    let u = clamp((vec2<f32>(p) + 0.5) / scale - 0.5, vec2<f32>(0.0), vec2<f32>(last));
    let t0 = vec2<i32>(floor(u));
    let f = u - vec2<f32>(t0);
    let tol = DEPTH_TOLERANCE_PER_PX * scale * abs(z) + P.ao2.z;
    var sum_a = 0.0;
    var sum_w = 0.0;
    var sum_bent = vec3<f32>(0.0);
    var best_dz = 3.0e38;
    var best_a = 1.0;
    var best_bent = vec3<f32>(0.0, 0.0, 1.0);
    for (var k = 0; k < 4; k += 1) {
        let o = vec2<i32>(k & 1, k >> 1u);
        // Within one texel of the centre (u stays inside the centre's block
        // widened by half a texel), so it indexes the 3x3 neighbourhood.
        let d = clamp(min(t0 + o, last) - centre + 1, vec2<i32>(0), vec2<i32>(2));
        let j = d.y * 3 + d.x;
        let bx = select(1.0 - f.x, f.x, o.x == 1);
        let by = select(1.0 - f.y, f.y, o.y == 1);
        let a = low[j].x;
        let dz = abs(low[j].y * P.ao2.w - z);
        let w = bx * by * max(0.0, 1.0 - dz / tol);
        sum_a += w * a;
        sum_w += w;
        sum_bent += w * low_bent[j];
        if (dz < best_dz) {
            best_dz = dz;
            best_a = a;
            best_bent = low_bent[j];
        }
    }
    var a = best_a;
    var bent = best_bent;
    if (sum_w > MIN_WEIGHT) {
        a = sum_a / sum_w;
        let len2 = dot(sum_bent, sum_bent);
        bent = select(best_bent, sum_bent * inverseSqrt(max(len2, 1.0e-30)), len2 > 1.0e-12);
    }
    let key = clamp(z / P.ao2.w, 0.0, 1.0);
    textureStore(ao_out, p, vec4<f32>(clamp(a, 0.0, 1.0), key, 0.0, 0.0));
    if (BENT_NORMALS) {
        textureStore(bent_out, p, vec4<f32>(bent, 1.0));
    }
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = vec2<i32>(gid.xy);
    let work = work_size();
    if (any(t >= work)) {
        return;
    }
    let last = max(work - 1, vec2<i32>(0));
    for (var j = 0; j < 9; j += 1) {
        let q = clamp(t + vec2<i32>(j % 3 - 1, j / 3 - 1), vec2<i32>(0), last);
        // (visibility, depth key) of the working texel.
        low[j] = textureLoad(ao_low, q, 0).xy;
        low_bent[j] = vec3<f32>(0.0, 0.0, 1.0);
        if (BENT_NORMALS) {
            low_bent[j] = textureLoad(bent_low, q, 0).xyz;
        }
    }
    let side = 1 << u32(P.res.x);
    let scale = f32(side);
    let start = t * side;
    let end = select((t + 1) * side, image_size(), t == last);
    for (var y = start.y; y < end.y; y += 1) {
        for (var x = start.x; x < end.x; x += 1) {
            upsample(vec2<i32>(x, y), t, last, scale);
        }
    }
}
