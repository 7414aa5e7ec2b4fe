//! Reading glTF accessors, here rather than with the gltf crate's readers
//! (whose only checks are `debug_assert`s: a release build reinterprets the
//! bytes of an accessor of the wrong type, or skips it). Every accessor is
//! checked before a byte of it is read: its type and component type against
//! what it is used for, its count, offset and stride against its buffer
//! view, the view against its buffer, and a sparse substitution's indices
//! against the count. A problem is a reason string (the caller names the
//! accessor and the mesh).

use gltf::accessor::{Accessor, DataType, Dimensions};
use gltf::buffer::View;
use std::borrow::Cow;

/// The name `KHR_mesh_quantization` goes by.
pub(crate) const QUANTIZATION: &str = "KHR_mesh_quantization";

/// Each buffer's bytes (`None`: the buffer has no data).
pub(crate) type Buffers<'a> = [Option<Cow<'a, [u8]>>];

/// Why an accessor cannot be read.
pub(crate) enum Problem {
    /// Malformed or of a kind this attribute may not be.
    Bad(String),
    /// Allowed only under [`QUANTIZATION`], which the file does not declare.
    Undeclared(String),
}

impl From<String> for Problem {
    fn from(s: String) -> Self {
        Problem::Bad(s)
    }
}

/// What a VEC3 accessor is used for.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Vec3Use {
    /// `POSITION`.
    Position,
    /// `NORMAL`.
    Normal,
}

fn type_name(dt: DataType) -> &'static str {
    match dt {
        DataType::I8 => "i8",
        DataType::U8 => "u8",
        DataType::I16 => "i16",
        DataType::U16 => "u16",
        DataType::U32 => "u32",
        DataType::F32 => "f32",
    }
}

fn dims_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

/// One component, dequantised as `KHR_mesh_quantization` (and the core
/// specification's normalised integers) define: signed `max(c / (2^(n-1) - 1), -1)`,
/// unsigned `c / (2^n - 1)`, and an integer that is not normalised as its value.
fn component(dt: DataType, normalized: bool, b: &[u8]) -> f32 {
    match dt {
        DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        DataType::I8 => {
            let c = f32::from(b[0] as i8);
            if normalized { (c / 127.0).max(-1.0) } else { c }
        }
        DataType::U8 => {
            let c = f32::from(b[0]);
            if normalized { c / 255.0 } else { c }
        }
        DataType::I16 => {
            let c = f32::from(i16::from_le_bytes([b[0], b[1]]));
            if normalized {
                (c / 32767.0).max(-1.0)
            } else {
                c
            }
        }
        DataType::U16 => {
            let c = f32::from(u16::from_le_bytes([b[0], b[1]]));
            if normalized { c / 65535.0 } else { c }
        }
        DataType::U32 => {
            let c = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32;
            if normalized { c / u32::MAX as f32 } else { c }
        }
    }
}

/// A VEC3 attribute's values (positions or normals, before any transform).
/// Float VEC3 always; under `KHR_mesh_quantization` (when `quantization` is
/// declared) also positions of i8 / u8 / i16 / u16, normalised or not, and
/// normals of normalised i8 / i16.
pub(crate) fn vec3(
    acc: &Accessor,
    buffers: &Buffers,
    usage: Vec3Use,
    quantization: bool,
) -> Result<Vec<[f32; 3]>, Problem> {
    let dt = acc.data_type();
    let normalized = acc.normalized();
    if acc.dimensions() != Dimensions::Vec3 {
        return Err(Problem::Bad(format!(
            "type {}, where VEC3 is required",
            dims_name(acc.dimensions())
        )));
    }
    let quantized = match (usage, dt, normalized) {
        (_, DataType::F32, false) => false,
        (_, DataType::F32, true) => {
            return Err(Problem::Bad("a float accessor cannot be normalized".into()));
        }
        (Vec3Use::Position, DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16, _) => true,
        (Vec3Use::Normal, DataType::I8 | DataType::I16, true) => true,
        _ => {
            return Err(Problem::Bad(format!(
                "component type {}{}, which this attribute may not have (f32, or under {QUANTIZATION} {})",
                type_name(dt),
                if normalized { " (normalized)" } else { "" },
                match usage {
                    Vec3Use::Position => "i8, u8, i16 or u16",
                    Vec3Use::Normal => "normalized i8 or i16",
                }
            )));
        }
    };
    if quantized && !quantization {
        return Err(Problem::Undeclared(format!(
            "{}{}",
            type_name(dt),
            if normalized { " (normalized)" } else { "" }
        )));
    }
    let size = dt.size();
    Ok(elements(acc, buffers, 3 * size, [0.0; 3], |b| {
        [
            component(dt, normalized, &b[..size]),
            component(dt, normalized, &b[size..2 * size]),
            component(dt, normalized, &b[2 * size..3 * size]),
        ]
    })?)
}

/// A `COLOR_0` accessor's values as linear RGBA: VEC3 (alpha 1) or VEC4 of
/// f32, normalised u8 or normalised u16 (the types the specification
/// allows), each component clamped into `[0, 1]` (a NaN becomes 0).
pub(crate) fn colors(acc: &Accessor, buffers: &Buffers) -> Result<Vec<[f32; 4]>, Problem> {
    let n = match acc.dimensions() {
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        d => {
            return Err(Problem::Bad(format!(
                "type {}, where colours are VEC3 or VEC4",
                dims_name(d)
            )));
        }
    };
    let dt = acc.data_type();
    let normalized = acc.normalized();
    match (dt, normalized) {
        (DataType::F32, false) | (DataType::U8 | DataType::U16, true) => {}
        _ => {
            return Err(Problem::Bad(format!(
                "component type {}{}, where colours are f32, normalized u8 or normalized u16",
                type_name(dt),
                if normalized { " (normalized)" } else { "" }
            )));
        }
    }
    let size = dt.size();
    Ok(elements(
        acc,
        buffers,
        n * size,
        [0.0, 0.0, 0.0, 1.0],
        |b| {
            let mut c = [1.0f32; 4];
            for (k, v) in c.iter_mut().enumerate().take(n) {
                let x = component(dt, normalized, &b[k * size..(k + 1) * size]);
                *v = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
            }
            c
        },
    )?)
}

/// An index accessor's values: SCALAR of u8, u16 or u32, not normalised.
pub(crate) fn indices(acc: &Accessor, buffers: &Buffers) -> Result<Vec<u32>, Problem> {
    if acc.dimensions() != Dimensions::Scalar {
        return Err(Problem::Bad(format!(
            "type {}, where indices are SCALAR",
            dims_name(acc.dimensions())
        )));
    }
    let dt = acc.data_type();
    if !matches!(dt, DataType::U8 | DataType::U16 | DataType::U32) {
        return Err(Problem::Bad(format!(
            "component type {}, where indices are u8, u16 or u32",
            type_name(dt)
        )));
    }
    if acc.normalized() {
        return Err(Problem::Bad("indices cannot be normalized".into()));
    }
    Ok(elements(acc, buffers, dt.size(), 0u32, |b| {
        index_value(dt, b)
    })?)
}

fn index_value(dt: DataType, b: &[u8]) -> u32 {
    match dt {
        DataType::U8 => u32::from(b[0]),
        DataType::U16 => u32::from(u16::from_le_bytes([b[0], b[1]])),
        _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

/// `count` elements of `elem` bytes, `stride` apart, all inside `data`.
struct Strided<'a> {
    data: &'a [u8],
    stride: usize,
    elem: usize,
}

impl Strided<'_> {
    fn get(&self, i: usize) -> &[u8] {
        let at = i * self.stride;
        &self.data[at..at + self.elem]
    }
}

/// Says why buffer `index` has no bytes.
fn no_data(index: usize) -> String {
    if index == 0 {
        "buffer 0 has no data (no `uri`, and the file has no GLB BIN chunk)".into()
    } else {
        format!("buffer {index} has no data (no `uri`; only buffer 0 may use the GLB BIN chunk)")
    }
}

/// The bytes of `count` elements of `elem` bytes at `offset` in `view`,
/// checked: the view inside its buffer, the stride (the view's, or `elem`
/// when it has none; refused when `packed` data may have none) at least
/// `elem`, and the last element inside the view.
fn strided<'a>(
    buffers: &'a Buffers,
    view: &View,
    offset: usize,
    count: usize,
    elem: usize,
    packed: bool,
) -> Result<Strided<'a>, String> {
    let buffer = view.buffer();
    let data = buffers
        .get(buffer.index())
        .and_then(Option::as_deref)
        .ok_or_else(|| no_data(buffer.index()))?;
    let (start, len) = (view.offset(), view.length());
    let end = start
        .checked_add(len)
        .filter(|&e| e <= buffer.length() && e <= data.len())
        .ok_or_else(|| {
            format!(
                "buffer view {} ({len} bytes at offset {start}) leaves buffer {} ({} bytes)",
                view.index(),
                buffer.index(),
                buffer.length().min(data.len())
            )
        })?;
    let stride = match view.stride() {
        Some(_) if packed => {
            return Err(format!(
                "buffer view {} has a byteStride, but sparse data is tightly packed",
                view.index()
            ));
        }
        Some(s) => s,
        None => elem,
    };
    if stride < elem {
        return Err(format!(
            "buffer view {}'s byteStride {stride} is less than the element size {elem}",
            view.index()
        ));
    }
    let need = match count {
        0 => Some(offset),
        n => (n - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(offset)),
    };
    match need {
        Some(need) if need <= len => Ok(Strided {
            data: &data[start + offset..end],
            stride,
            elem,
        }),
        _ => Err(format!(
            "{count} elements of {elem} bytes, {stride} bytes apart from offset {offset}, leave buffer view {} ({len} bytes)",
            view.index()
        )),
    }
}

/// Every element of `acc`, decoded by `decode` from its `elem` bytes, with
/// a sparse substitution applied. An accessor with no view starts as zeros
/// (the specification's rule; gltf-json refuses it unless it is sparse).
fn elements<T: Copy>(
    acc: &Accessor,
    buffers: &Buffers,
    elem: usize,
    zero: T,
    decode: impl Fn(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    let count = acc.count();
    let mut out = match acc.view() {
        Some(view) => {
            let s = strided(buffers, &view, acc.offset(), count, elem, false)?;
            (0..count).map(|i| decode(s.get(i))).collect()
        }
        None => vec![zero; count],
    };
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        if n > count {
            return Err(format!(
                "sparse count {n} exceeds the accessor's count {count}"
            ));
        }
        let it = sparse.indices().index_type();
        let isize = match it {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        let idt = [DataType::U8, DataType::U16, DataType::U32][isize / 2];
        let is = strided(
            buffers,
            &sparse.indices().view(),
            sparse.indices().offset(),
            n,
            isize,
            true,
        )
        .map_err(|e| format!("sparse indices: {e}"))?;
        let vs = strided(
            buffers,
            &sparse.values().view(),
            sparse.values().offset(),
            n,
            elem,
            true,
        )
        .map_err(|e| format!("sparse values: {e}"))?;
        let mut previous: Option<usize> = None;
        for k in 0..n {
            let i = index_value(idt, is.get(k)) as usize;
            if i >= count {
                return Err(format!(
                    "sparse index {i} is not below the accessor's count {count}"
                ));
            }
            if previous.is_some_and(|p| i <= p) {
                return Err(format!(
                    "sparse indices are not strictly increasing ({i} after {})",
                    previous.unwrap_or(0)
                ));
            }
            out[i] = decode(vs.get(k));
            previous = Some(i);
        }
    }
    Ok(out)
}
