// Shared by the graph's composites (prepended to each shader's source).

const PI: f32 = 3.14159265358979;
// Display transform: 1 - exp(-x * EXPOSURE), then gamma for an Rgba8Unorm
// target shown through an sRGB view (as sao-scene's shading composite does).
const EXPOSURE: f32 = 1.0;
const DISPLAY_GAMMA: f32 = 2.2;
// Below this squared length a vector has no usable direction.
const MIN_LENGTH_SQ: f32 = 1e-12;

fn load_clamped(t: texture_2d<f32>, p: vec2<i32>) -> vec4<f32> {
    let last = vec2<i32>(textureDimensions(t)) - vec2<i32>(1);
    return textureLoad(t, clamp(p, vec2<i32>(0), last), 0);
}

fn normalize_or(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let l2 = dot(v, v);
    // `l2 > MIN_LENGTH_SQ` is false for NaN, so NaN falls back too.
    if (l2 > MIN_LENGTH_SQ) {
        return v * inverseSqrt(l2);
    }
    return fallback;
}

fn display(linear: vec3<f32>) -> vec4<f32> {
    let c = max(linear, vec3<f32>(0.0));
    let mapped = vec3<f32>(1.0) - exp(-c * EXPOSURE);
    return vec4<f32>(pow(clamp(mapped, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / DISPLAY_GAMMA)), 1.0);
}
