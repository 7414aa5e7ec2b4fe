// Pass 4: one axis of the separable depth-aware (bilateral) reconstruction.
// Reads (visibility, key) and writes (blurred visibility, the same key), so the
// second axis still sees the key. Sky (key = 1) passes through untouched.

// 0: horizontal, 1: vertical.
override AXIS: u32 = 0u;

// The reference's edge term: weight *= max(0, 1 - EDGE_SHARPNESS * 2000 * |dkey|).
const KEY_SCALE: f32 = 2000.0;
// Base weight every in-edge tap gets on top of its Gaussian weight (reference).
const TAP_FLOOR: f32 = 0.3;

@group(0) @binding(1) var ao_src: texture_2d<f32>;
@group(0) @binding(2) var ao_dst: texture_storage_2d<rg32float, write>;

fn gauss(k: i32) -> f32 {
    return P.blur_weights[k >> 2u][k & 3];
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vec2<i32>(gid.xy);
    let size = image_size();
    if (any(p >= size)) {
        return;
    }
    let centre = textureLoad(ao_src, p, 0).xy;
    let key0 = centre.y;
    if (key0 >= 1.0) {
        textureStore(ao_dst, p, vec4<f32>(centre, 0.0, 0.0));
        return;
    }
    let step = select(vec2<i32>(1, 0), vec2<i32>(0, 1), AXIS == 1u) * P.counts2.y;
    let g0 = gauss(0);
    var sum = centre.x * g0;
    var total = g0;
    let sharp = P.blur.x * KEY_SCALE;
    for (var k = 1; k <= P.counts2.x; k += 1) {
        let g = gauss(k);
        for (var side = -1; side <= 1; side += 2) {
            let q = p + step * (k * side);
            if (any(q < vec2<i32>(0)) || any(q >= size)) {
                continue;
            }
            let tap = textureLoad(ao_src, q, 0).xy;
            let w = (TAP_FLOOR + g) * max(0.0, 1.0 - sharp * abs(tap.y - key0));
            sum += tap.x * w;
            total += w;
        }
    }
    // total >= g0 > 0, so this never divides by zero.
    textureStore(ao_dst, p, vec4<f32>(clamp(sum / total, 0.0, 1.0), key0, 0.0, 0.0));
}
