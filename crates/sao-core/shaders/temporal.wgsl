// Pass 3b, temporal accumulation (only when SaoSettings::temporal is set):
// blends this frame's raw visibility into a per-texel running mean of the
// previous frames, reprojected with the camera's motion. At the working
// level, between sampling and the blur.
//
// Each texel's camera-space point is moved into the previous frame's camera
// space (the host's current-to-previous matrix) and projected to the pixel
// it was seen at; the history texel there is used only when it stored a
// point at the same depth (within temporal2.x |z| + temporal2.y): a surface
// uncovered this frame (disocclusion), a texel that left the screen or sky
// starts again from this frame alone. The sample count n grows by one per
// frame up to the cap N (temporal.w): a running mean up to N frames, then an
// exponential average with weight 1 / N.
//
// The sampling pass hands over the linear obscurance o (see `finish` in
// common.wgsl); the mean of o is accumulated and mapped to visibility here.
// History (Rg32Uint, 8 bytes a texel): x = the mean obscurance's f32 bits,
// rounded to 14 mantissa bits, with the frame count n in the 9 lowest bits
// (n <= N <= 256; relative precision 2^-14, 6e-5, far below one frame's
// contribution 1 / N), y = the f32 bits of the camera-space z of the point
// it describes. Unsigned texels keep every bit as written (a float format
// could flush the small values the count makes of a zero mean).
//
// With MOTION_VECTORS the previous pixel comes from the engine's per-pixel
// motion instead (previous uv = uv - motion.xy * motion_scale), so moving
// objects find their own history; the depth test still compares against the
// camera-reprojected z, which rejects (starts again) rather than ghosts
// where an object moved along the view direction.
//
// This file is the pass's bindings and entry point; the step itself is
// temporal_step.wgsl, prepended (`sao_core::shaders::TEMPORAL`).

@group(0) @binding(1) var raw: texture_2d<f32>;
@group(0) @binding(2) var z_pyramid: texture_2d<f32>;
@group(0) @binding(3) var history: texture_2d<u32>;
@group(0) @binding(4) var ao_out: texture_storage_2d<r32float, write>;
@group(0) @binding(5) var history_out: texture_storage_2d<rg32uint, write>;
@group(0) @binding(6) var motion: texture_2d<f32>;

fn level() -> u32 {
    return u32(P.level);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = vec2<i32>(gid.xy);
    if (any(t >= work_size())) {
        return;
    }
    let current = textureLoad(raw, t, 0).x;
    let z = textureLoad(z_pyramid, t, i32(level())).x;
    textureStore(ao_out, t, vec4<f32>(accumulate(t, z, current), 0.0, 0.0, 0.0));
}
