// One pixel of two (object id, depth) target pairs, for picking: the ids
// (index + 1, 0 on sky) and the depths' bits, into a storage buffer the CPU
// reads (a depth texture cannot be copied one texel at a time).
@group(0) @binding(0) var<uniform> at: vec4<u32>;
@group(0) @binding(1) var id_a: texture_2d<u32>;
@group(0) @binding(2) var depth_a: texture_depth_2d;
@group(0) @binding(3) var id_b: texture_2d<u32>;
@group(0) @binding(4) var depth_b: texture_depth_2d;
@group(0) @binding(5) var<storage, read_write> out: array<u32, 4>;

@compute @workgroup_size(1)
fn main() {
    // The host asks for a pixel inside the targets; each load is clamped
    // to its own texture all the same.
    out[0] = textureLoad(id_a, min(at.xy, textureDimensions(id_a) - 1u), 0).x;
    out[1] = bitcast<u32>(textureLoad(depth_a, min(at.xy, textureDimensions(depth_a) - 1u), 0));
    out[2] = textureLoad(id_b, min(at.xy, textureDimensions(id_b) - 1u), 0).x;
    out[3] = bitcast<u32>(textureLoad(depth_b, min(at.xy, textureDimensions(depth_b) - 1u), 0));
}
