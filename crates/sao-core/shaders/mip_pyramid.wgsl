// Pass 2: one level of the z pyramid from the level below it, by the paper's
// rotated-grid point sample (no averaging across depth edges).
// z[m+1](x, y) = z[m](2x + ((y & 1) ^ 1), 2y + ((x & 1) ^ 1)), fetch clamped.

@group(0) @binding(1) var z_src: texture_2d<f32>;
@group(0) @binding(2) var z_dst: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vec2<i32>(gid.xy);
    let dst_dims = vec2<i32>(textureDimensions(z_dst));
    if (any(p >= dst_dims)) {
        return;
    }
    let src_dims = vec2<i32>(textureDimensions(z_src));
    let s = vec2<i32>(2 * p.x + ((p.y & 1) ^ 1), 2 * p.y + ((p.x & 1) ^ 1));
    let z = textureLoad(z_src, clamp(s, vec2<i32>(0), src_dims - 1), 0).x;
    textureStore(z_dst, p, vec4<f32>(z, 0.0, 0.0, 0.0));
}
