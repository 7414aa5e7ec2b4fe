// Pass 5 (half and quarter resolution only): the joint bilateral upsample.
// Reads mip 0 of the z pyramid, the (visibility, key) of the working level L
// and, with bent normals on, its bent normals; writes the full-resolution
// (visibility, key) and bent normals. A working texel's depth is read back
// from its key (key = z / z_key_far, clamped at 1 where the disk is under a
// pixel and A is 1 anyway), so the pass makes one z fetch per pixel, not five.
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

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vec2<i32>(gid.xy);
    let size = image_size();
    if (any(p >= size)) {
        return;
    }
    let z = textureLoad(z_pyramid, clamp(p, vec2<i32>(0), size - 1), 0).x;
    if (is_sky(z)) {
        textureStore(ao_out, p, vec4<f32>(1.0, 1.0, 0.0, 0.0));
        if (BENT_NORMALS) {
            textureStore(bent_out, p, vec4<f32>(0.0, 0.0, 1.0, 0.0));
        }
        return;
    }
    let lvl = P.res.x;
    let last = max(work_size() - 1, vec2<i32>(0));
    let scale = f32(1 << u32(lvl));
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
        let t = min(t0 + o, last);
        let bx = select(1.0 - f.x, f.x, o.x == 1);
        let by = select(1.0 - f.y, f.y, o.y == 1);
        let low = textureLoad(ao_low, t, 0).xy;
        let a = low.x;
        let zt = low.y * P.ao2.w;
        var bent = vec3<f32>(0.0, 0.0, 1.0);
        if (BENT_NORMALS) {
            bent = textureLoad(bent_low, t, 0).xyz;
        }
        let dz = abs(zt - z);
        let w = bx * by * max(0.0, 1.0 - dz / tol);
        sum_a += w * a;
        sum_w += w;
        sum_bent += w * bent;
        if (dz < best_dz) {
            best_dz = dz;
            best_a = a;
            best_bent = bent;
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
