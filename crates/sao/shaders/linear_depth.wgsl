// Pass 1: hardware depth -> camera-space z (negative), written to mip 0 of the
// z pyramid. Sky pixels get the finite sentinel SKY_Z; nothing here divides by zero.

@group(0) @binding(1) var depth_in: texture_depth_2d;
@group(0) @binding(2) var z_out: texture_storage_2d<r32float, write>;

fn linearize(d: f32) -> f32 {
    // Sky: the clear value (1 standard, 0 reversed-Z) or beyond it.
    if ((d - P.camera.z) * P.camera.w >= 0.0) {
        return SKY_Z;
    }
    let num = P.depth_coef.x * d + P.depth_coef.y;
    let den = P.depth_coef.z * d + P.depth_coef.w;
    // Keep |num / den| <= Z_MAX without ever dividing by zero.
    let min_den = abs(num) / Z_MAX;
    let safe_den = select(-1.0, 1.0, den >= 0.0) * max(abs(den), max(min_den, 1.0e-30));
    return clamp(num / safe_den, -Z_MAX, 0.0);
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
