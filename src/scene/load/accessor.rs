//! Checked accessor reads.
//!
//! The `gltf` crate's reader trusts the file (it asserts element sizes and unwraps sparse
//! values), so accessors are read here with every byte range checked first: element `i` lives
//! at `view.offset + accessor.offset + i·stride` and must end inside both the buffer view and
//! its buffer. Sparse accessors are supported (base values, or zeros without a buffer view,
//! then the listed elements replaced).

use std::borrow::Cow;

use gltf::accessor::{DataType, Dimensions};

use super::SceneError;
use super::buffers::view_bytes;

/// The most elements one accessor may have (2^28), so that a corrupt count cannot ask for an
/// allocation that aborts the process. Accessors backed by data are bounded by their buffer
/// anyway; this only bites sparse accessors without a buffer view.
const MAX_ELEMENTS: usize = 1 << 28;

/// What a read needs besides the accessor: the buffers, and the words for its errors.
pub(super) struct Ctx<'a> {
    /// Every buffer's bytes.
    pub buffers: &'a [Cow<'a, [u8]>],
    /// The file, for messages.
    pub file: &'a str,
}

impl Ctx<'_> {
    /// A [`SceneError::BadAccessor`] for `accessor` read by `user`.
    fn error(&self, accessor: &gltf::Accessor, user: &str, reason: String) -> SceneError {
        SceneError::BadAccessor {
            file: self.file.to_owned(),
            accessor: accessor.index(),
            user: user.to_owned(),
            reason,
        }
    }

    /// Reads a float attribute of `N` components per element (`VEC2` for UVs, `VEC3` for
    /// positions). Integer components are converted as glTF says: normalized ones to
    /// `[0, 1]` / `[-1, 1]` (`c / 255`, `max(c / 127, -1)`, …), others as their value
    /// (`KHR_mesh_quantization`).
    pub fn floats<const N: usize>(
        &self,
        accessor: &gltf::Accessor,
        user: &str,
    ) -> Result<Vec<[f32; N]>, SceneError> {
        let dimensions = accessor.dimensions();
        if dimensions.multiplicity() != N || matches!(dimensions, Dimensions::Mat2) {
            return Err(self.error(
                accessor,
                user,
                format!("it holds {dimensions:?} elements, but VEC{N} are needed"),
            ));
        }
        let ty = accessor.data_type();
        let normalized = accessor.normalized();
        self.elements(accessor, user, [0.0; N], |b| {
            std::array::from_fn(|c| float(&b[c * ty.size()..], ty, normalized))
        })
    }

    /// Reads an index accessor (`SCALAR` of `UNSIGNED_BYTE`, `UNSIGNED_SHORT` or
    /// `UNSIGNED_INT`).
    pub fn indices(&self, accessor: &gltf::Accessor, user: &str) -> Result<Vec<u32>, SceneError> {
        let ty = accessor.data_type();
        let dimensions = accessor.dimensions();
        if dimensions != Dimensions::Scalar
            || !matches!(ty, DataType::U8 | DataType::U16 | DataType::U32)
        {
            return Err(self.error(
                accessor,
                user,
                format!(
                    "indices must be scalars of UNSIGNED_BYTE, UNSIGNED_SHORT or \
                     UNSIGNED_INT, but it holds {dimensions:?} of {ty:?}"
                ),
            ));
        }
        self.elements(accessor, user, 0, |b| unsigned(b, ty))
    }

    /// Reads an `EXT_mesh_opacity_micromap` `micromapIndices` accessor: `SCALAR` of
    /// `UNSIGNED_BYTE`, `UNSIGNED_SHORT`, `UNSIGNED_INT` or `SHORT`, not normalized (the draft's
    /// `INT`, 5124, is no glTF 2.0 component type, and the document parser refuses it). Each
    /// element as its signed value: unsigned elements of the four highest bit patterns
    /// (`2^n − 4 ..= 2^n − 1`) are the special indices −4 … −1 they stand for.
    pub fn micromap_indices(
        &self,
        accessor: &gltf::Accessor,
        user: &str,
    ) -> Result<Vec<i64>, SceneError> {
        let ty = accessor.data_type();
        let dimensions = accessor.dimensions();
        if dimensions != Dimensions::Scalar
            || !matches!(
                ty,
                DataType::U8 | DataType::U16 | DataType::U32 | DataType::I16
            )
        {
            return Err(self.error(
                accessor,
                user,
                format!(
                    "micromap indices must be scalars of UNSIGNED_BYTE, UNSIGNED_SHORT,                      UNSIGNED_INT or SHORT, but it holds {dimensions:?} of {ty:?}"
                ),
            ));
        }
        if accessor.normalized() {
            return Err(self.error(
                accessor,
                user,
                "micromap indices must not be normalized".to_owned(),
            ));
        }
        self.elements(accessor, user, 0i64, |b| {
            let bits = 8 * ty.size() as u32;
            let raw = unsigned(b, ty) as i64;
            match ty {
                DataType::I16 => {
                    // Sign-extend from the component's width.
                    (raw << (64 - bits)) >> (64 - bits)
                }
                _ if raw >= (1i64 << bits) - 4 => raw - (1i64 << bits),
                _ => raw,
            }
        })
    }

    /// Reads every element of `accessor` with `read` (given a slice that starts at the element
    /// and holds at least one element), applying sparse substitution.
    fn elements<T: Copy>(
        &self,
        accessor: &gltf::Accessor,
        user: &str,
        zero: T,
        read: impl Fn(&[u8]) -> T,
    ) -> Result<Vec<T>, SceneError> {
        let count = accessor.count();
        if count > MAX_ELEMENTS {
            return Err(self.error(
                accessor,
                user,
                format!("its count {count} is more than the {MAX_ELEMENTS} supported"),
            ));
        }
        let size = accessor.size();
        let mut out = match accessor.view() {
            Some(view) => {
                let bytes =
                    view_bytes(&view, self.buffers).map_err(|r| self.error(accessor, user, r))?;
                let stride = view.stride().unwrap_or(size);
                strided(bytes, accessor.offset(), stride, size, count, &read)
                    .map_err(|r| self.error(accessor, user, r))?
            }
            None => {
                let mut zeros = reserved(count).map_err(|r| self.error(accessor, user, r))?;
                zeros.resize(count, zero);
                zeros
            }
        };
        if let Some(sparse) = accessor.sparse() {
            let n = sparse.count();
            let fail = |r: String| self.error(accessor, user, format!("sparse {r}"));
            let indices = sparse.indices();
            let index_view = indices.view();
            let index_type = match indices.index_type() {
                gltf::accessor::sparse::IndexType::U8 => DataType::U8,
                gltf::accessor::sparse::IndexType::U16 => DataType::U16,
                gltf::accessor::sparse::IndexType::U32 => DataType::U32,
            };
            let index_bytes = view_bytes(&index_view, self.buffers).map_err(fail)?;
            let index_size = index_type.size();
            let targets = strided(
                index_bytes,
                indices.offset(),
                index_view.stride().unwrap_or(index_size),
                index_size,
                n,
                &|b| unsigned(b, index_type),
            )
            .map_err(|r| fail(format!("indices: {r}")))?;
            let values = sparse.values();
            let value_view = values.view();
            let value_bytes = view_bytes(&value_view, self.buffers).map_err(fail)?;
            let replacements = strided(
                value_bytes,
                values.offset(),
                value_view.stride().unwrap_or(size),
                size,
                n,
                &read,
            )
            .map_err(|r| fail(format!("values: {r}")))?;
            for (target, value) in targets.into_iter().zip(replacements) {
                let slot = out.get_mut(target as usize).ok_or_else(|| {
                    fail(format!(
                        "index {target} is past the accessor's count {count}"
                    ))
                })?;
                *slot = value;
            }
        }
        Ok(out)
    }
}

/// Reads `count` elements of `size` bytes, `stride` apart, from `offset` into `bytes`; or says
/// why they do not fit.
fn strided<T>(
    bytes: &[u8],
    offset: usize,
    stride: usize,
    size: usize,
    count: usize,
    read: &impl Fn(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    if count == 0 {
        return Ok(Vec::new());
    }
    if stride < size {
        return Err(format!(
            "its byteStride {stride} is smaller than one element ({size} bytes)"
        ));
    }
    let end = (count as u128 - 1) * stride as u128 + size as u128 + offset as u128;
    if end > bytes.len() as u128 {
        return Err(format!(
            "{count} elements of {size} bytes, {stride} apart from byte {offset}, end at byte \
             {end}, but its buffer view has only {} bytes",
            bytes.len()
        ));
    }
    // In range: the last element ends at `end <= bytes.len()`.
    let mut out = reserved(count)?;
    out.extend((0..count).map(|i| read(&bytes[offset + i * stride..offset + i * stride + size])));
    Ok(out)
}

/// An empty vector with room for `count` elements, or why there is none (the allocation
/// failed: the process is not aborted).
fn reserved<T>(count: usize) -> Result<Vec<T>, String> {
    let mut out = Vec::new();
    out.try_reserve_exact(count).map_err(|_| {
        format!(
            "cannot allocate {} bytes for its {count} elements",
            count as u128 * size_of::<T>() as u128
        )
    })?;
    Ok(out)
}

/// One integer component as `u32`. `b` holds at least one component of type `ty`.
fn unsigned(b: &[u8], ty: DataType) -> u32 {
    match ty {
        DataType::U8 | DataType::I8 => b[0] as u32,
        DataType::U16 | DataType::I16 => u16::from_le_bytes([b[0], b[1]]) as u32,
        DataType::U32 | DataType::F32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

/// One component as `f32`, normalized integers mapped as the glTF spec's table says.
/// `b` holds at least one component of type `ty`.
fn float(b: &[u8], ty: DataType, normalized: bool) -> f32 {
    match (ty, normalized) {
        (DataType::F32, _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        (DataType::U8, true) => b[0] as f32 / 255.0,
        (DataType::U8, false) => b[0] as f32,
        (DataType::I8, true) => (b[0] as i8 as f32 / 127.0).max(-1.0),
        (DataType::I8, false) => b[0] as i8 as f32,
        (DataType::U16, true) => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
        (DataType::U16, false) => u16::from_le_bytes([b[0], b[1]]) as f32,
        (DataType::I16, true) => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
        (DataType::I16, false) => i16::from_le_bytes([b[0], b[1]]) as f32,
        (DataType::U32, true) => {
            u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32 / u32::MAX as f32
        }
        (DataType::U32, false) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
    }
}
