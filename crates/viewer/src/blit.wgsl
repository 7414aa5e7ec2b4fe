// Shows the rendered view inside egui's render pass (a paint callback):
// one triangle covering the viewport egui set to the view's rectangle, each
// pixel filtered from the view texture. The texture holds gamma-encoded
// RGBA8; written as is to a gamma framebuffer, decoded first for an sRGB one
// (which encodes it again on store).

// 1 when the framebuffer format is sRGB.
override SRGB_TARGET: u32 = 0u;

@group(0) @binding(0) var view_texture: texture_2d<f32>;
@group(0) @binding(1) var view_sampler: sampler;

struct Varyings {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> Varyings {
    // (0, 0), (2, 0), (0, 2): a triangle whose [0, 1] square fills the viewport.
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return Varyings(vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0), uv);
}

@fragment
fn fs_main(v: Varyings) -> @location(0) vec4<f32> {
    let c = textureSampleLevel(view_texture, view_sampler, v.uv, 0.0);
    if (SRGB_TARGET == 1u) {
        return vec4<f32>(pow(c.rgb, vec3<f32>(2.2)), c.a);
    }
    return c;
}
