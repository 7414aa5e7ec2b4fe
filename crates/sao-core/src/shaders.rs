//! The WGSL sources of every SAO pass, shared by the wgpu node (`sao`) and
//! any other host (an engine's own pipeline cache). Each pass file expects
//! [`COMMON`] (the `Params` uniform block at group 0, binding 0, and the
//! helpers) prepended: [`with_common`]. Override constants (`BENT_NORMALS`,
//! `AXIS`, ...) are documented at the top of each file.

/// The uniform block (`Params`, laid out as [`crate::uniforms::GpuParams`])
/// and the helpers every pass uses.
pub const COMMON: &str = include_str!("../shaders/common.wgsl");
/// Pass 1: hardware depth to camera-space z.
pub const LINEAR_DEPTH: &str = include_str!("../shaders/linear_depth.wgsl");
/// Pass 2: one level of the z pyramid.
pub const MIP_PYRAMID: &str = include_str!("../shaders/mip_pyramid.wgsl");
/// Pass 3: spiral taps and the estimator.
pub const SAMPLE_AO: &str = include_str!("../shaders/sample_ao.wgsl");
/// Temporal accumulation's per-texel step (`accumulate`), without bindings:
/// every host runs it inside the sampling pass ([`sample_ao_temporal`]).
pub const TEMPORAL_STEP: &str = include_str!("../shaders/temporal_step.wgsl");
/// Pass 4: one axis of the bilateral blur.
pub const BILATERAL_BLUR: &str = include_str!("../shaders/bilateral_blur.wgsl");
/// Pass 5: the joint bilateral upsample.
pub const UPSAMPLE: &str = include_str!("../shaders/upsample.wgsl");
/// Pass 6: visibility into a compact render target (vertex `vs`, fragment
/// `fs`; needs no [`COMMON`]).
pub const OUTPUT: &str = include_str!("../shaders/output.wgsl");

/// [`COMMON`] followed by a pass's own source.
pub fn with_common(pass: &str) -> String {
    format!("{COMMON}\n{pass}")
}

/// [`LINEAR_DEPTH`] for a single-sampled depth input, or for a multisampled
/// one (declared `texture_depth_multisampled_2d`, where `textureLoad`'s last
/// argument is the sample index, 0, instead of the mip level, 0).
pub fn linear_depth(multisampled: bool) -> String {
    if multisampled {
        LINEAR_DEPTH.replace("texture_depth_2d", "texture_depth_multisampled_2d")
    } else {
        LINEAR_DEPTH.to_string()
    }
}

/// [`SAMPLE_AO`] for a single-sampled normal input, or for a multisampled
/// one (declared `texture_multisampled_2d<f32>`, read at sample 0).
pub fn sample_ao(multisampled_normals: bool) -> String {
    if multisampled_normals {
        SAMPLE_AO.replace(
            "var normals_in: texture_2d<f32>;",
            "var normals_in: texture_multisampled_2d<f32>;",
        )
    } else {
        SAMPLE_AO.to_string()
    }
}

/// The one-layer stub of `second_layer_z` in [`SAMPLE_AO`].
const SECOND_LAYER_STUB: &str =
    "fn second_layer_z(t: vec2<i32>, m: i32) -> f32 {\n    return SKY_Z;\n}";

/// [`sample_ao`] for a second depth layer: `second_layer_z` reads the second
/// layer's z pyramid, declared at group 0, binding 5 (`texture_2d<f32>`,
/// R32Float, the first pyramid's size and levels); compile it with the
/// override `TWO_LAYERS = true`. The one-layer source declares no binding 5,
/// so hosts without a second layer bind what they always did.
pub fn sample_ao_two_layers(multisampled_normals: bool) -> String {
    let source = sample_ao(multisampled_normals);
    assert!(
        source.contains(SECOND_LAYER_STUB),
        "sample_ao.wgsl lost its second_layer_z stub"
    );
    source.replace(
        SECOND_LAYER_STUB,
        "@group(0) @binding(5) var z2_pyramid: texture_2d<f32>;\nfn second_layer_z(t: vec2<i32>, m: i32) -> f32 {\n    return textureLoad(z2_pyramid, t, m).x;\n}",
    )
}

/// The sampling pass's `accumulate` stub in [`SAMPLE_AO`] (with the
/// `MOTION_VECTORS` override it declares for hosts that set it).
const TEMPORAL_STUB: &str = "override MOTION_VECTORS: bool = false;\nfn accumulate(t: vec2<i32>, z: f32, current: f32) -> f32 {\n    return current;\n}";

/// A sampling source ([`sample_ao`] or [`sample_ao_two_layers`]) with
/// temporal accumulation fused in: compile it with `TEMPORAL = true`; each
/// texel's smoothed obscurance goes through [`TEMPORAL_STEP`], which reads the
/// previous history at binding 6 (`texture_2d<u32>`, Rg32Uint), writes the
/// next at binding 7 (`texture_storage_2d<rg32uint, write>`) and, with
/// `MOTION_VECTORS`, reads the engine's motion at binding 8
/// (`texture_2d<f32>`). The one-layer source declares nothing at 5: a host
/// whose layouts are positional (the `sao` node) binds a stand-in there, one
/// with explicit indices (bevy_sao) leaves 5 out.
pub fn sample_ao_temporal(source: &str) -> String {
    assert!(
        source.contains(TEMPORAL_STUB),
        "sample_ao.wgsl lost its accumulate stub"
    );
    source.replace(
        TEMPORAL_STUB,
        &format!(
            "@group(0) @binding(6) var history: texture_2d<u32>;\n@group(0) @binding(7) var history_out: texture_storage_2d<rg32uint, write>;\n@group(0) @binding(8) var motion: texture_2d<f32>;\n{TEMPORAL_STEP}"
        ),
    )
}

/// A pass source with every `override` declaration turned into a `const`,
/// for hosts whose pipeline cache cannot set pipeline-overridable constants
/// (Bevy 0.19's descriptors have no `constants` field). `values` gives the
/// overridden ones, as wgpu takes them (`f64`: a bool is `!= 0`, integers
/// must be whole and in range); the rest keep their declared defaults. Each
/// variant is then its own shader module. An error names what is wrong: a
/// name in `values` the source does not declare (or given twice), a value
/// that is not finite or does not fit the constant's type, an override left
/// without a default, or one this function cannot parse (`@id(..)`).
pub fn specialize(source: &str, values: &[(&str, f64)]) -> Result<String, String> {
    let mut used = vec![false; values.len()];
    let mut out = String::with_capacity(source.len());
    for line in source.lines() {
        let trimmed = line.trim_start();
        if !trimmed.starts_with("override ") {
            if trimmed.contains("override ") && trimmed.starts_with('@') {
                return Err(format!("cannot specialise `{trimmed}`"));
            }
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let rest = &trimmed["override ".len()..];
        let (name, rest) = rest
            .split_once(':')
            .ok_or_else(|| format!("no type in `{trimmed}`"))?;
        let name = name.trim();
        let (ty, default) = match rest.split_once('=') {
            Some((ty, d)) => (ty.trim(), Some(d.trim().trim_end_matches(';').trim())),
            None => (rest.trim().trim_end_matches(';').trim(), None),
        };
        let given: Vec<usize> = (0..values.len()).filter(|&i| values[i].0 == name).collect();
        if given.len() > 1 {
            return Err(format!("{name} given {} times", given.len()));
        }
        let value = match given.first() {
            Some(&i) => {
                used[i] = true;
                let v = values[i].1;
                let whole = v.is_finite() && v.fract() == 0.0;
                match ty {
                    "bool" if v.is_finite() => (v != 0.0).to_string(),
                    "u32" if whole && (0.0..=f64::from(u32::MAX)).contains(&v) => {
                        format!("{}u", v as u32)
                    }
                    "i32" if whole && (f64::from(i32::MIN)..=f64::from(i32::MAX)).contains(&v) => {
                        format!("{}i", v as i32)
                    }
                    "f32" if v.is_finite() && v.abs() <= f64::from(f32::MAX) => {
                        format!("{:?}f", v as f32)
                    }
                    _ => return Err(format!("{name}: {v} does not fit {ty}")),
                }
            }
            None => default
                .ok_or_else(|| format!("{name} has no default and no value"))?
                .to_string(),
        };
        out.push_str(&format!("const {name}: {ty} = {value};\n"));
    }
    match used.iter().position(|u| !u) {
        Some(i) => Err(format!("no override named {}", values[i].0)),
        None => Ok(out),
    }
}
