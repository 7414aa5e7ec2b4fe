// The one shading formula every composite uses (sao-scene's shade.wgsl, the
// viewer's display.wgsl): a material of a given albedo (grey 0.8 by default) lit by a sun and a
// sky-coloured ambient term whose colour follows the normal's y; visibility
// scales the ambient term only. Prepended to each composite's own source.

// The sky's display colour.
const SKY_COLOR = vec3<f32>(0.62, 0.72, 0.86);

// The albedo of a surface without a colour of its own (sao_scene::DEFAULT_ALBEDO).
const DEFAULT_ALBEDO: f32 = 0.8;

// Linear radiance of a view-space normal `n` of linear `albedo` under the
// sun direction `sun_dir` (view space, unit) with ambient visibility `vis`.
fn shade_lit_albedo(n: vec3<f32>, sun_dir: vec3<f32>, vis: f32, albedo: vec3<f32>) -> vec3<f32> {
    let sky_light = mix(vec3<f32>(0.25, 0.22, 0.2), vec3<f32>(0.45, 0.5, 0.6), 0.5 + 0.5 * n.y);
    let sun = max(dot(n, sun_dir), 0.0) * vec3<f32>(0.75, 0.7, 0.6);
    return albedo * (sky_light * vis + sun);
}

// shade_lit_albedo of the default grey.
fn shade_lit(n: vec3<f32>, sun_dir: vec3<f32>, vis: f32) -> vec3<f32> {
    return shade_lit_albedo(n, sun_dir, vis, vec3<f32>(DEFAULT_ALBEDO));
}

// Linear colour to the gamma-encoded value stored in an Rgba8Unorm image.
fn display_encode(c: vec3<f32>) -> vec4<f32> {
    return vec4<f32>(pow(clamp(c, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2)), 1.0);
}
