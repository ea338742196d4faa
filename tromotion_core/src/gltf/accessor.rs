//! Bounds-checked accessor reading (every component type, byte strides,
//! normalised integers, sparse accessors). Never panics on bad offsets: every
//! range is checked against the buffer and reported as [`ImportError::Accessor`].

use super::ImportError;
use ::gltf::accessor::{sparse::IndexType, Accessor, DataType, Dimensions};
use ::gltf::buffer::View;

/// Largest component count of an accessor without a buffer view (16 Mi floats).
const MAX_ZERO_FILLED_COMPONENTS: usize = 1 << 24;

/// Buffer bytes by glTF buffer index.
pub(crate) type Buffers<'a> = &'a [&'a [u8]];

fn err(accessor: &Accessor, reason: impl Into<String>) -> ImportError {
    ImportError::Accessor { accessor: accessor.index(), reason: reason.into() }
}

/// The bytes of a buffer view, checked against its buffer.
fn view_bytes<'b>(accessor: &Accessor, view: &View, buffers: Buffers<'b>) -> Result<&'b [u8], ImportError> {
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| err(accessor, format!("buffer {} is missing", view.buffer().index())))?;
    let start = view.offset();
    let end = start
        .checked_add(view.length())
        .filter(|&e| e <= buffer.len())
        .ok_or_else(|| err(accessor, format!("buffer view {} (offset {start}, length {}) runs past the end of buffer {} ({} bytes)", view.index(), view.length(), view.buffer().index(), buffer.len())))?;
    Ok(&buffer[start..end])
}

fn component(bytes: &[u8], ty: DataType, normalized: bool) -> f32 {
    match ty {
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        DataType::U8 => {
            let v = bytes[0] as f32;
            if normalized { v / 255.0 } else { v }
        }
        DataType::I8 => {
            let v = bytes[0] as i8 as f32;
            if normalized { (v / 127.0).max(-1.0) } else { v }
        }
        DataType::U16 => {
            let v = u16::from_le_bytes([bytes[0], bytes[1]]) as f32;
            if normalized { v / 65535.0 } else { v }
        }
        DataType::I16 => {
            let v = i16::from_le_bytes([bytes[0], bytes[1]]) as f32;
            if normalized { (v / 32767.0).max(-1.0) } else { v }
        }
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
    }
}

/// Reads `count` elements of `dims` components from `bytes` at `offset` with
/// `stride`, appending to `out`.
#[allow(clippy::too_many_arguments)]
fn read_elements(
    accessor: &Accessor,
    bytes: &[u8],
    offset: usize,
    stride: usize,
    count: usize,
    dims: usize,
    ty: DataType,
    normalized: bool,
    out: &mut Vec<f32>,
) -> Result<(), ImportError> {
    let element = dims * ty.size();
    if count == 0 {
        return Ok(());
    }
    let needed = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(element))
        .ok_or_else(|| err(accessor, "size overflows"))?;
    if needed > bytes.len() {
        return Err(err(accessor, format!("needs {needed} bytes of its buffer view, which has {}", bytes.len())));
    }
    out.reserve(count * dims);
    for i in 0..count {
        let base = offset + i * stride;
        for c in 0..dims {
            let at = base + c * ty.size();
            out.push(component(&bytes[at..at + ty.size()], ty, normalized));
        }
    }
    Ok(())
}

/// Reads an accessor as `f32` components (normalised integers divided out,
/// other integers converted exactly), flattened: `count * dims` values.
pub(crate) fn read_f32(accessor: &Accessor, buffers: Buffers) -> Result<Vec<f32>, ImportError> {
    let dims = accessor.dimensions().multiplicity();
    let ty = accessor.data_type();
    let count = accessor.count();
    let normalized = accessor.normalized();
    if count > super::MAX_ACCESSOR_ELEMENTS {
        return Err(err(accessor, format!("count {count} is larger than the supported {}", super::MAX_ACCESSOR_ELEMENTS)));
    }
    let mut out = Vec::new();
    match accessor.view() {
        Some(view) => {
            let bytes = view_bytes(accessor, &view, buffers)?;
            let element = dims * ty.size();
            let stride = view.stride().unwrap_or(element);
            if stride < element {
                return Err(err(accessor, format!("byte stride {stride} is smaller than an element ({element} bytes)")));
            }
            read_elements(accessor, bytes, accessor.offset(), stride, count, dims, ty, normalized, &mut out)?;
        }
        None => {
            // No buffer view: zeros (then sparse values). Nothing backs the count
            // in the file, so bound it: a few bytes must not claim gigabytes.
            if count * dims > MAX_ZERO_FILLED_COMPONENTS {
                return Err(err(accessor, format!("has no buffer view and {count} elements; at most {} components can be zero-filled", MAX_ZERO_FILLED_COMPONENTS)));
            }
            out.resize(count * dims, 0.0)
        }
    }
    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        if n > count {
            return Err(err(accessor, format!("sparse count {n} exceeds the accessor count {count}")));
        }
        let iv = sparse.indices().view();
        let index_type = match sparse.indices().index_type() {
            IndexType::U8 => DataType::U8,
            IndexType::U16 => DataType::U16,
            IndexType::U32 => DataType::U32,
        };
        let mut indices = Vec::new();
        let ib = view_bytes(accessor, &iv, buffers)?;
        read_elements(accessor, ib, sparse.indices().offset(), index_type.size(), n, 1, index_type, false, &mut indices)?;
        let vv = sparse.values().view();
        let vb = view_bytes(accessor, &vv, buffers)?;
        let mut values = Vec::new();
        read_elements(accessor, vb, sparse.values().offset(), dims * ty.size(), n, dims, ty, normalized, &mut values)?;
        for (k, &index) in indices.iter().enumerate() {
            let index = index as usize;
            if index >= count {
                return Err(err(accessor, format!("sparse index {index} is past the accessor count {count}")));
            }
            out[index * dims..(index + 1) * dims].copy_from_slice(&values[k * dims..(k + 1) * dims]);
        }
    }
    Ok(out)
}

/// Reads an accessor of the expected shape, checking its dimensions and
/// component types.
pub(crate) fn read_checked(
    accessor: &Accessor,
    buffers: Buffers,
    what: &str,
    dims: Dimensions,
    allowed: &[DataType],
) -> Result<Vec<f32>, ImportError> {
    if accessor.dimensions() != dims {
        return Err(err(accessor, format!("{what} must be {dims:?}, found {:?}", accessor.dimensions())));
    }
    if !allowed.contains(&accessor.data_type()) {
        return Err(err(accessor, format!("{what} must have component type {allowed:?}, found {:?}", accessor.data_type())));
    }
    read_f32(accessor, buffers)
}
