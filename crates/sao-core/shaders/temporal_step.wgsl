// Temporal accumulation (only when SaoSettings::temporal is set), fused
// into the sampling pass (`sao_core::shaders::sample_ao_temporal`): each
// working texel's smoothed obscurance is blended into a per-texel running
// mean of the previous frames, reprojected with the camera's motion, before
// it is stored. `sample_ao_temporal` declares, beside it, `history`
// (texture_2d<u32>), `history_out` (texture_storage_2d<rg32uint, write>) and
// `motion` (texture_2d<f32>, the engine's motion vectors); `level()` is
// sample_ao.wgsl's.
//
// Each texel's camera-space point is moved into the previous frame's camera
// space (the host's current-to-previous matrix, P.reprojection) and
// projected to the pixel it was seen at; the history texel there is used
// only when it stored a point at the same depth (within P.reject_rel |z| +
// P.reject_abs): a surface uncovered this frame (disocclusion), a texel
// that left the screen or sky starts again from this frame alone. The frame
// count n grows by one per frame up to the cap N (P.temporal_cap): a running
// mean up to N frames, then an exponential average with weight 1 / N.
//
// The estimator hands over the linear obscurance o (see `finish` in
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

// Read `motion` for the previous pixel instead of the camera reprojection.
override MOTION_VECTORS: bool = false;

// The low bits of a history texel's x that hold the frame count.
const COUNT_MASK: u32 = 0x1ffu;
// The largest mean obscurance stored (its rounding cannot reach infinity).
const MAX_MEAN: f32 = 1.0e30;

// A history texel: mean obscurance a (>= 0), frame count n in [0, 256],
// camera-space z.
fn pack_history(a: f32, n: f32, z: f32) -> vec4<u32> {
    let bits = (bitcast<u32>(clamp(a, 0.0, MAX_MEAN)) + 0x100u) & ~COUNT_MASK;
    return vec4<u32>(bits | (u32(n) & COUNT_MASK), bitcast<u32>(z), 0u, 0u);
}

// The full-resolution pixel (fractional) where camera-space point p projects.
fn project(p: vec3<f32>) -> vec2<f32> {
    let s = mix(1.0, -p.z, P.perspective);
    return (p.xy / max(s, 1.0e-30) - P.proj_info.zw) / P.proj_info.xy;
}

// Working texel t (camera-space z, inside the level): blends this frame's
// linear obscurance `current` into t's reprojected history, writes t's next
// history texel, and returns the visibility to store.
fn accumulate(t: vec2<i32>, z: f32, current: f32) -> f32 {
    let size = work_size();
    if (is_sky(z)) {
        textureStore(history_out, t, pack_history(0.0, 0.0, z));
        return 1.0;
    }
    let source = source_pixel(t, level());
    let c = view_pos(vec2<f32>(source) + 0.5, z);
    let prev = (P.reprojection * vec4<f32>(c, 1.0)).xyz;
    var px = project(prev);
    if (MOTION_VECTORS) {
        let full = vec2<f32>(image_size());
        let m = textureLoad(motion, clamp(source, vec2<i32>(0), image_size() - 1), 0).xy * P.motion_scale;
        // A texel beyond +-2 uv sends the pixel off screen, where it is
        // rejected. No output takes its value from px: even a non-finite
        // texel only picks which (clamped) history texel is read and whether
        // it is used.
        let sane = all(abs(m) <= vec2<f32>(2.0));
        let prev_uv = select(vec2<f32>(-4.0), (vec2<f32>(source) + 0.5) / full - m, sane);
        px = prev_uv * full;
    }
    // The previous frame's texel at the working level (pixel >> level).
    let scale = f32(1u << level());
    let h_texel = vec2<i32>(floor(px / scale));
    // Branch-free: the history texel is always read (clamped) and dropped
    // by select where it does not describe this point.
    let inside = all(h_texel >= vec2<i32>(0)) && all(h_texel < size) && prev.z < 0.0;
    let h = textureLoad(history, clamp(h_texel, vec2<i32>(0), size - 1), 0).xy;
    let h_mean = bitcast<f32>(h.x & ~COUNT_MASK);
    let h_count = f32(h.x & COUNT_MASK);
    let h_z = bitcast<f32>(h.y);
    let tolerance = P.reject_rel * abs(prev.z) + P.reject_abs;
    let same_surface = inside && P.temporal_reset < 0.5 && !is_sky(h_z)
        && abs(h_z - prev.z) <= tolerance && h_count >= 1.0;
    let n = select(1.0, min(h_count + 1.0, P.temporal_cap), same_surface);
    let a = select(current, h_mean + (current - h_mean) / n, same_surface);
    textureStore(history_out, t, pack_history(a, n, z));
    return faded(max(0.0, 1.0 - a), disk_fade(z));
}
