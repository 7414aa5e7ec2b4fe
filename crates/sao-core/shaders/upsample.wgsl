// Pass 5 (half and quarter resolution only): the joint bilateral upsample.
// Reads mip 0 and the working level L of the z pyramid, the visibility of
// level L and, with bent normals on, its bent normals; writes the
// full-resolution visibility and bent normals. A working texel's depth is
// taken through the blur key (`blur_key`, clamped at the key's far end, where
// the disk is under a pixel and A is 1 anyway), as the blur sees it.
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
@group(0) @binding(4) var ao_out: texture_storage_2d<r32float, write>;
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
        textureStore(ao_out, p, vec4<f32>(1.0, 0.0, 0.0, 0.0));
        if (BENT_NORMALS) {
            textureStore(bent_out, p, vec4<f32>(0.0, 0.0, 1.0, 0.0));
        }
        return;
    }
    let lvl = P.level;
    let last = max(work_size() - 1, vec2<i32>(0));
    let scale = f32(1 << u32(lvl));
    let u = clamp((vec2<f32>(p) + 0.5) / scale - 0.5, vec2<f32>(0.0), vec2<f32>(last));
    let t0 = vec2<i32>(floor(u));
    let f = u - vec2<f32>(t0);
    let tol = DEPTH_TOLERANCE_PER_PX * scale * abs(z) + P.quad_dz;
    let t1 = min(t0 + 1, last);
    let taps = array<vec2<i32>, 4>(t0, vec2<i32>(t1.x, t0.y), vec2<i32>(t0.x, t1.y), t1);
    let bilinear = vec4<f32>((1.0 - f.x) * (1.0 - f.y), f.x * (1.0 - f.y), (1.0 - f.x) * f.y, f.x * f.y);
    let av = vec4<f32>(
        textureLoad(ao_low, taps[0], 0).x,
        textureLoad(ao_low, taps[1], 0).x,
        textureLoad(ao_low, taps[2], 0).x,
        textureLoad(ao_low, taps[3], 0).x,
    );
    // A working texel's depth, as its key (clamped at the key's far end,
    // where the disk is under a pixel and A is 1 anyway) turns it back.
    let zl = vec4<f32>(
        blur_key(textureLoad(z_pyramid, taps[0], lvl).x) * P.key_far,
        blur_key(textureLoad(z_pyramid, taps[1], lvl).x) * P.key_far,
        blur_key(textureLoad(z_pyramid, taps[2], lvl).x) * P.key_far,
        blur_key(textureLoad(z_pyramid, taps[3], lvl).x) * P.key_far,
    );
    let dz = abs(zl - z);
    let w = bilinear * max(vec4<f32>(0.0), 1.0 - dz / tol);
    let sum_w = w.x + w.y + w.z + w.w;
    // The texel nearest in depth, for when all four are across an edge.
    var best = 0;
    var best_dz = dz.x;
    for (var k = 1; k < 4; k += 1) {
        if (dz[k] < best_dz) {
            best_dz = dz[k];
            best = k;
        }
    }
    var a = av[best];
    if (sum_w > MIN_WEIGHT) {
        a = dot(w, av) / sum_w;
    }
    var bent = vec3<f32>(0.0, 0.0, 1.0);
    if (BENT_NORMALS) {
        let b0 = textureLoad(bent_low, taps[0], 0).xyz;
        let b1 = textureLoad(bent_low, taps[1], 0).xyz;
        let b2 = textureLoad(bent_low, taps[2], 0).xyz;
        let b3 = textureLoad(bent_low, taps[3], 0).xyz;
        let sum_bent = w.x * b0 + w.y * b1 + w.z * b2 + w.w * b3;
        let best_bent = textureLoad(bent_low, taps[best], 0).xyz;
        let len2 = dot(sum_bent, sum_bent);
        bent = select(best_bent, sum_bent * inverseSqrt(max(len2, 1.0e-30)), sum_w > MIN_WEIGHT && len2 > 1.0e-12);
    }
    textureStore(ao_out, p, vec4<f32>(clamp(a, 0.0, 1.0), 0.0, 0.0, 0.0));
    if (BENT_NORMALS) {
        textureStore(bent_out, p, vec4<f32>(bent, 1.0));
    }
}
