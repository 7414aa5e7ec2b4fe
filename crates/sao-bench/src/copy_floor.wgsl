// The timing floor: a plain full-screen copy of an R32Float texture.
@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var dst: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let dims = vec2<i32>(textureDimensions(dst));
    let p = vec2<i32>(gid.xy);
    if (any(p >= dims)) {
        return;
    }
    let v = textureLoad(src, min(p, vec2<i32>(textureDimensions(src)) - 1), 0);
    textureStore(dst, p, v);
}
