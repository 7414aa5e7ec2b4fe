// The viewport passes of a camera whose viewport is smaller than its
// render target (split screen). Bevy's prepass textures are target-sized,
// with this camera's pixels in its viewport rectangle, and PBR reads the AO
// texture at framebuffer coordinates. So:
// - crop: the rectangle's depth and normals to viewport-sized textures (at
//   their origin) that SAO's passes read like a full-target camera's;
// - place: SAO's viewport-sized visibility back into the rectangle of a
//   target-sized texture (drawn with the render pass's viewport on it).
// Every load is clamped to its texture.

struct Rect {
    // Top-left pixel of the viewport in the target.
    origin: vec2<u32>,
    // Viewport size in pixels.
    size: vec2<u32>,
}

@group(0) @binding(0) var<uniform> rect: Rect;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // (-1, -1), (3, -1), (-1, 3): covers the viewport once.
    let x = f32(i32(i & 1u) * 4 - 1);
    let y = f32(i32(i >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 0.0, 1.0);
}

@group(0) @binding(1) var depth_in: texture_depth_2d;
@group(0) @binding(2) var normals_in: texture_2d<f32>;

struct Cropped {
    @location(0) normal: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn crop(@builtin(position) frag: vec4<f32>) -> Cropped {
    let p = vec2<i32>(frag.xy) + vec2<i32>(rect.origin);
    let depth_dims = vec2<i32>(textureDimensions(depth_in));
    let normal_dims = vec2<i32>(textureDimensions(normals_in));
    var out: Cropped;
    out.depth = clamp(textureLoad(depth_in, clamp(p, vec2<i32>(0), depth_dims - 1), 0), 0.0, 1.0);
    out.normal = textureLoad(normals_in, clamp(p, vec2<i32>(0), normal_dims - 1), 0);
    return out;
}

@group(0) @binding(3) var visibility_in: texture_2d<f32>;

@fragment
fn place(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let dims = vec2<i32>(textureDimensions(visibility_in));
    let p = vec2<i32>(frag.xy) - vec2<i32>(rect.origin);
    let a = clamp(textureLoad(visibility_in, clamp(p, vec2<i32>(0), dims - 1), 0).x, 0.0, 1.0);
    return vec4<f32>(a, 0.0, 0.0, 1.0);
}
