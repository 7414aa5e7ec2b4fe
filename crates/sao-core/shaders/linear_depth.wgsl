// Pass 1: hardware depth -> camera-space z (negative), written to mip 0 of the
// z pyramid. Sky pixels (depth at the far / clear value) get the finite
// sentinel SKY_Z; nothing here divides by zero.

@group(0) @binding(1) var depth_in: texture_depth_2d;
@group(0) @binding(2) var z_out: texture_storage_2d<r32float, write>;

fn linearize(d: f32) -> f32 {
    let reversed = P.reversed_z > 0.5;
    // u: 1 at the near plane, 0 at the far plane / sky; w = 1 - u. Each is
    // computed from d directly, so neither loses precision near its zero.
    let u = select(1.0 - d, d, reversed);
    let w = select(d, 1.0 - d, reversed);
    if (u <= 0.0) {
        return SKY_Z;
    }
    let n = P.near;
    if (P.perspective < 0.5) {
        // Orthographic: z = -(n + w (f - n)).
        return max(-(n + w * P.far_minus_near), -Z_MAX);
    }
    // Perspective: z = -n / (u + w n / f). Both terms are >= 0: no cancellation,
    // and the denominator is kept >= n / Z_MAX so z stays finite.
    let den = u + w * P.near_over_far;
    return -n / max(den, n / Z_MAX);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vec2<i32>(gid.xy);
    let size = image_size();
    if (any(p >= size)) {
        return;
    }
    let dims = vec2<i32>(textureDimensions(depth_in));
    let d = textureLoad(depth_in, clamp(p, vec2<i32>(0), dims - 1), 0);
    textureStore(z_out, p, vec4<f32>(linearize(d), 0.0, 0.0, 0.0));
}
