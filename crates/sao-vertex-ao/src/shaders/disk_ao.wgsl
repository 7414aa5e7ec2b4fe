// Per-vertex disk ambient occlusion (Bunnell, GPU Gems 2 ch. 14): one
// invocation per receiver walks the emitter nodes in depth-first order (skip
// links, no stack), opening a parent only when the receiver is close, and
// writes vec4(Σ w·shadow·v, Σ w·shadow). Inputs: params, nodes, receivers,
// per-node weights (pass-1 accessibility in pass 2; 1 in pass 1).

// 0: the printed equation, 1: the book's code (on-axis disk solid angle / 2π).
override FORM: u32 = 1u;

const PI: f32 = 3.14159265358979;
// The 4 of min(1, 4 cos θ_R).
const RECEIVER_GAIN: f32 = 4.0;
// r² below COINCIDENT · A: the emitter is the receiver itself (a seam duplicate).
const COINCIDENT: f32 = 1e-8;
// Floor of a parent's coherence in the descent test (a cluster whose normals
// cancel is opened from 1/sqrt(MIN_COHERENCE) times further, not forever).
const MIN_COHERENCE: f32 = 0.3;
// Node.element of a parent.
const PARENT: u32 = 0xffffffffu;

struct Node {
    position: vec3<f32>,
    area: f32,
    normal: vec3<f32>,
    radius: f32,
    skip: u32,
    element: u32,
    // |Σ a n| / Σ a of the descendants, in [0, 1]; 1 for a leaf.
    coherence: f32,
    pad: u32,
}

struct Receiver {
    position: vec3<f32>,
    element: u32,
    normal: vec3<f32>,
    pad: u32,
}

struct Params {
    node_count: u32,
    receiver_offset: u32,
    receiver_count: u32,
    // Invocations per dispatch row (the dispatch is 2D past 65535 groups).
    row: u32,
    // Open a parent when r² · coherence < descend · max(A, radius²); 0 for the flat list.
    descend: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> nodes: array<Node>;
@group(0) @binding(2) var<storage, read> receivers: array<Receiver>;
@group(0) @binding(3) var<storage, read> weights: array<f32>;
@group(0) @binding(4) var<storage, read_write> gathered: array<vec4<f32>>;

// vec4(v, shadow) cast on the receiver (p, n) by disk (e, n_e, A); zero when
// behind the receiver's plane, facing away, or coincident. Every division has
// a positive divisor: r² > COINCIDENT · A > 0 and s ≥ r > 0.
fn shadow_term(p: vec3<f32>, n: vec3<f32>, e: vec3<f32>, n_e: vec3<f32>, A: f32) -> vec4<f32> {
    let d = e - p;
    let r2 = dot(d, d);
    if !(A > 0.0) || !(r2 > COINCIDENT * A) {
        return vec4<f32>(0.0);
    }
    let r = sqrt(r2);
    let v = d / r;
    let cos_theta_r = dot(n, v);
    let cos_theta_e = min(-dot(n_e, v), 1.0);
    if !(cos_theta_r > 0.0) || !(cos_theta_e > 0.0) {
        return vec4<f32>(0.0);
    }
    let a_over_pi = A / PI;
    let s = sqrt(r2 + a_over_pi);
    var shadow: f32;
    if FORM == 0u {
        shadow = r / s * cos_theta_e * max(1.0, RECEIVER_GAIN * cos_theta_r);
    } else {
        // 1 - r/s written as (s² - r²) / (s (s + r)): no cancellation for A << r².
        shadow = a_over_pi / (s * (s + r)) * cos_theta_e * min(1.0, RECEIVER_GAIN * cos_theta_r);
    }
    return vec4<f32>(v, shadow);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let local = id.x + id.y * params.row;
    if local >= params.receiver_count {
        return;
    }
    let k = params.receiver_offset + local;
    let receiver = receivers[k];
    let p = receiver.position;
    let n = receiver.normal;
    var shadow = 0.0;
    var towards = vec3<f32>(0.0);
    var i = 0u;
    while i < params.node_count {
        let node = nodes[i];
        if node.element == PARENT {
            let d = node.position - p;
            let size2 = max(node.area, node.radius * node.radius);
            if dot(d, d) * max(node.coherence, MIN_COHERENCE) < params.descend * size2 {
                i = i + 1u;
                continue;
            }
        } else if node.element == receiver.element {
            i = node.skip;
            continue;
        }
        let t = shadow_term(p, n, node.position, node.normal, node.area);
        let s = t.w * weights[i];
        shadow = shadow + s;
        towards = towards + s * t.xyz;
        // skip > i always; the max guards a corrupt buffer against looping forever.
        i = max(node.skip, i + 1u);
    }
    gathered[k] = vec4<f32>(towards, shadow);
}
