// Pass 6, only with a compact SaoDescriptor::output: the final visibility
// (the R32Float chain's last target) written to an R16Float or
// R8Unorm render target that lighting passes can sample with filtering.
// One full-screen triangle; each fragment reads its own texel.

@group(0) @binding(0) var visibility_in: texture_2d<f32>;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // (-1, -1), (3, -1), (-1, 3): covers the viewport once.
    let x = f32(i32(i & 1u) * 4 - 1);
    let y = f32(i32(i >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 0.0, 1.0);
}

@fragment
fn fs(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let dims = vec2<i32>(textureDimensions(visibility_in));
    let p = clamp(vec2<i32>(frag.xy), vec2<i32>(0), dims - 1);
    let a = clamp(textureLoad(visibility_in, p, 0).x, 0.0, 1.0);
    return vec4<f32>(a, 0.0, 0.0, 1.0);
}
