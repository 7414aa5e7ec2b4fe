//! The GLB container (glTF 2.0 binary): a 12-byte header, then chunks of
//! (u32 length, u32 type, data). Split here, borrowing from the file's
//! bytes, with every length checked (the gltf crate's splitter subtracts the
//! header size from the declared length unchecked and copies the BIN chunk).

/// A GLB file's JSON chunk and, if present, its BIN chunk, both borrowed.
pub(crate) struct Split<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

const MAGIC: &[u8; 4] = b"glTF";
const JSON: u32 = 0x4E4F_534A;
const BIN: u32 = 0x004E_4942;

/// Whether `bytes` start like a GLB file (else they are taken as JSON).
pub(crate) fn is_glb(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB file, or says what is wrong with its container. The first
/// chunk must be JSON; the BIN chunk, if any, is the second; chunks of other
/// types are skipped (the specification reserves them for extensions).
pub(crate) fn split(bytes: &[u8]) -> Result<Split<'_>, String> {
    if !is_glb(bytes) {
        return Err("no GLB magic".into());
    }
    let version = u32_at(bytes, 4).ok_or("the 12-byte header is cut short")?;
    if version != 2 {
        return Err(format!("GLB version {version} (only 2 is supported)"));
    }
    let length = u32_at(bytes, 8).ok_or("the 12-byte header is cut short")? as usize;
    if length < 12 || length > bytes.len() {
        return Err(format!(
            "the header declares {length} bytes, the file has {}",
            bytes.len()
        ));
    }
    let bytes = &bytes[..length];
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    let mut index = 0usize;
    while at < bytes.len() {
        let (Some(len), Some(kind)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
            return Err(format!("chunk {index}'s 8-byte header is cut short"));
        };
        let start = at + 8;
        let end = start
            .checked_add(len as usize)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| {
                format!(
                    "chunk {index} declares {len} bytes, {} remain",
                    bytes.len() - start
                )
            })?;
        let data = &bytes[start..end];
        match (index, kind) {
            (0, JSON) => json = Some(data),
            (0, _) => return Err(format!("the first chunk is of type {kind:#010x}, not JSON")),
            (_, JSON) => return Err(format!("chunk {index} is a second JSON chunk")),
            (1, BIN) => bin = Some(data),
            (_, BIN) => {
                return Err(format!(
                    "chunk {index} is a BIN chunk (only the second may be)"
                ));
            }
            _ => {}
        }
        at = end;
        index += 1;
    }
    let json = json.ok_or("no JSON chunk")?;
    Ok(Split { json, bin })
}

/// The JSON chunk of a GLB file that may end right after it (the BIN chunk
/// is not needed, or not read): the header's total length is not checked
/// against the bytes present, the JSON chunk's own length is.
pub(crate) fn json_chunk(bytes: &[u8]) -> Result<&[u8], String> {
    let version = u32_at(bytes, 4).ok_or("the 12-byte header is cut short")?;
    if version != 2 {
        return Err(format!("GLB version {version} (only 2 is supported)"));
    }
    let (Some(len), Some(kind)) = (u32_at(bytes, 12), u32_at(bytes, 16)) else {
        return Err("the JSON chunk's header is cut short".into());
    };
    if kind != JSON {
        return Err(format!("the first chunk is of type {kind:#010x}, not JSON"));
    }
    20usize
        .checked_add(len as usize)
        .and_then(|end| bytes.get(20..end))
        .ok_or_else(|| {
            format!(
                "the JSON chunk declares {len} bytes, {} remain",
                bytes.len().saturating_sub(20)
            )
        })
}
