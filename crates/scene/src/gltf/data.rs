//! Binary data of a glTF document: buffers (GLB BIN chunk, data URIs, files beside the glTF)
//! loaded lazily, only when an accessor or image needs them, and accessors decoded to plain
//! numbers with every offset, stride and count checked against the bytes that exist.

use super::GltfError;
use crate::SceneLimits;
use ::gltf::json;
use ::gltf::json::accessor::{ComponentType, Type};
use ::gltf::json::validation::Checked;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Why a URI could not be read.
pub(super) enum UriError {
    /// Reading a file failed.
    Io(PathBuf, std::io::Error),
    /// The URI names a file outside the glTF file's folder (absolute, or escaping it through
    /// `..` or a symlink) and outside URIs are not allowed; the reason says which.
    Outside(String),
    /// The URI itself is unusable.
    Other(String),
}

impl UriError {
    /// The importer's error for this URI failure; `other` wraps [`UriError::Other`].
    pub(super) fn into_gltf(
        self,
        file: &Path,
        uri: &str,
        other: impl FnOnce(String) -> GltfError,
    ) -> GltfError {
        match self {
            UriError::Io(what, source) => GltfError::Io {
                file: file.to_path_buf(),
                what,
                source,
            },
            UriError::Outside(reason) => GltfError::OutsideFolder {
                file: file.to_path_buf(),
                uri: uri.to_owned(),
                reason,
            },
            UriError::Other(reason) => other(reason),
        }
    }
}

/// The buffers of one document, loaded on first use.
pub(super) struct Data<'a> {
    root: &'a json::Root,
    file: &'a Path,
    base_dir: &'a Path,
    blob: Option<&'a [u8]>,
    buffers: Vec<Option<Cow<'a, [u8]>>>,
    limits: &'a SceneLimits,
    /// Whether URIs may name files outside `base_dir` (trusted pipelines only).
    allow_outside: bool,
}

impl<'a> Data<'a> {
    pub(super) fn new(
        root: &'a json::Root,
        file: &'a Path,
        base_dir: &'a Path,
        blob: Option<&'a [u8]>,
        limits: &'a SceneLimits,
        allow_outside: bool,
    ) -> Self {
        Self {
            root,
            file,
            base_dir,
            blob,
            buffers: vec![None; root.buffers.len()],
            limits,
            allow_outside,
        }
    }

    fn buffer_error(&self, buffer: usize, reason: impl Into<String>) -> GltfError {
        GltfError::Buffer {
            file: self.file.to_path_buf(),
            buffer,
            reason: reason.into(),
        }
    }

    /// Reads a URI relative to the glTF file: a `data:` URI with base64 payload or a relative
    /// (percent-encoded) path. Other schemes (http, file) are refused, and so (unless
    /// `allow_outside`) is any path that does not stay inside the glTF file's folder; see
    /// [`contained_path`].
    pub(super) fn read_uri(&self, uri: &str) -> Result<Vec<u8>, UriError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, payload) = rest
                .split_once(";base64,")
                .ok_or_else(|| UriError::Other("data URI is not base64-encoded".into()))?;
            let decoded_bytes = payload.len() as u64 / 4 * 3;
            if decoded_bytes > self.limits.max_file_bytes {
                return Err(UriError::Other(format!(
                    "data URI holds about {decoded_bytes} bytes, above the limit of {}",
                    self.limits.max_file_bytes
                )));
            }
            return base64::decode(payload.trim_end())
                .map_err(|e| UriError::Other(format!("data URI is not valid base64: {e}")));
        }
        // A scheme is letters before a ':' that comes before any '/'.
        if let Some((scheme, _)) = uri.split_once(':') {
            if !scheme.contains('/')
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
            {
                return Err(UriError::Other(format!(
                    "URI `{uri}` has scheme `{scheme}:`; only relative paths and data: URIs are supported"
                )));
            }
        }
        let decoded = percent_decode(uri);
        let path = if self.allow_outside {
            self.base_dir.join(&decoded)
        } else {
            contained_path(self.base_dir, &decoded)?
        };
        let metadata = std::fs::metadata(&path).map_err(|e| UriError::Io(path.clone(), e))?;
        if !metadata.is_file() {
            return Err(UriError::Other(format!(
                "`{}` is not a regular file",
                path.display()
            )));
        }
        if metadata.len() > self.limits.max_file_bytes {
            return Err(UriError::Other(format!(
                "`{}` is {} bytes, above the limit of {}",
                path.display(),
                metadata.len(),
                self.limits.max_file_bytes
            )));
        }
        std::fs::read(&path).map_err(|e| UriError::Io(path, e))
    }

    /// The bytes of buffer `index`, at least `byteLength` of them.
    pub(super) fn buffer(&mut self, index: usize) -> Result<&[u8], GltfError> {
        let Some(buffer) = self.root.buffers.get(index) else {
            return Err(self.buffer_error(index, "does not exist"));
        };
        if self.buffers[index].is_none() {
            let bytes: Cow<'a, [u8]> = match &buffer.uri {
                None => Cow::Borrowed(self.blob.ok_or_else(|| {
                    self.buffer_error(index, "has no uri and the file has no GLB BIN chunk")
                })?),
                Some(uri) => Cow::Owned(self.read_uri(uri).map_err(|e| {
                    e.into_gltf(self.file, uri, |reason| self.buffer_error(index, reason))
                })?),
            };
            let declared = buffer.byte_length.0;
            if (bytes.len() as u64) < declared {
                return Err(self.buffer_error(
                    index,
                    format!("has {} bytes but its byteLength is {declared}", bytes.len()),
                ));
            }
            self.buffers[index] = Some(bytes);
        }
        Ok(self.buffers[index].as_deref().unwrap_or_default())
    }

    /// The bytes of buffer view `index` and its byte stride, if it has one.
    pub(super) fn view(&mut self, index: usize) -> Result<(&[u8], Option<usize>), GltfError> {
        let file = self.file;
        let invalid = |problems: String| GltfError::Invalid {
            file: file.to_path_buf(),
            problems,
        };
        let view = self.root.buffer_views.get(index).ok_or_else(|| {
            invalid(format!(
                "buffer view {index} is used, but the file has {} buffer views",
                self.root.buffer_views.len()
            ))
        })?;
        let start = view.byte_offset.map_or(0, |o| o.0);
        let end = start.saturating_add(view.byte_length.0);
        let stride = view.byte_stride.map(|s| s.0);
        let bytes = self.buffer(view.buffer.value())?;
        let slice = usize::try_from(start)
            .ok()
            .zip(usize::try_from(end).ok())
            .and_then(|(s, e)| bytes.get(s..e))
            .ok_or_else(|| {
                invalid(format!(
                    "bufferViews[{index}] (bytes {start}..{end}) lies outside its buffer of {} bytes",
                    bytes.len()
                ))
            })?;
        Ok((slice, stride))
    }

    /// Decodes accessor `index` as `components` numbers per element, converted to f32
    /// (integer components honour `normalized`).
    pub(super) fn read_f32(
        &mut self,
        index: usize,
        components: usize,
    ) -> Result<Vec<f32>, GltfError> {
        self.read(index, components, &ALL_COMPONENTS, convert_f32)
    }

    /// Decodes index accessor `index` (SCALAR, unsigned byte/short/int) to u32.
    pub(super) fn read_indices(&mut self, index: usize) -> Result<Vec<u32>, GltfError> {
        self.read(
            index,
            1,
            &[ComponentType::U8, ComponentType::U16, ComponentType::U32],
            |bytes, ty, _| match ty {
                ComponentType::U8 => f64::from(bytes[0]),
                ComponentType::U16 => f64::from(u16::from_le_bytes([bytes[0], bytes[1]])),
                _ => f64::from(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]])),
            },
        )
        .map(|values: Vec<f64>| values.into_iter().map(|v| v as u32).collect())
    }

    fn read<T: Copy + Default>(
        &mut self,
        index: usize,
        components: usize,
        allowed: &[ComponentType],
        convert: impl Fn(&[u8], ComponentType, bool) -> T,
    ) -> Result<Vec<T>, GltfError> {
        let root = self.root;
        let file = self.file;
        let accessor = root
            .accessors
            .get(index)
            .ok_or_else(|| accessor_error(file, index, "does not exist"))?;
        let Checked::Valid(ty) = accessor.type_ else {
            return Err(accessor_error(file, index, "has an invalid type"));
        };
        let Checked::Valid(component) = accessor.component_type else {
            return Err(accessor_error(file, index, "has an invalid componentType"));
        };
        let component = component.0;
        if ty.multiplicity() != components || matches!(ty, Type::Mat2 | Type::Mat3 | Type::Mat4) {
            return Err(accessor_error(
                file,
                index,
                format!("has type {ty:?} but {components} components are needed here"),
            ));
        }
        if !allowed.contains(&component) {
            return Err(accessor_error(
                file,
                index,
                format!("has component type {component:?}, which is not allowed here"),
            ));
        }
        let count = accessor.count.0;
        let max_elements = self.limits.max_triangles.saturating_mul(3);
        if count > max_elements {
            return Err(accessor_error(
                file,
                index,
                format!("has {count} elements, above the limit of {max_elements}"),
            ));
        }
        let count = count as usize;
        let component_bytes = component.size();
        let element_bytes = component_bytes * components;
        let normalized = accessor.normalized;
        let mut values = vec![T::default(); count * components];
        if let (Some(view), true) = (accessor.buffer_view, count > 0) {
            let offset = accessor.byte_offset.map_or(0, |o| o.0) as usize;
            let (bytes, stride) = self.view(view.value())?;
            let stride = stride.unwrap_or(element_bytes);
            if stride < element_bytes {
                return Err(accessor_error(
                    file,
                    index,
                    format!(
                        "byteStride {stride} is smaller than its {element_bytes}-byte elements"
                    ),
                ));
            }
            let needed = (count - 1)
                .checked_mul(stride)
                .and_then(|n| n.checked_add(offset))
                .and_then(|n| n.checked_add(element_bytes));
            if needed.is_none_or(|needed| needed > bytes.len()) {
                let len = bytes.len();
                return Err(accessor_error(file, index,
                    format!("{count} elements at offset {offset} with stride {stride} do not fit its {len}-byte buffer view"),
                ));
            }
            for (element, out) in values.chunks_exact_mut(components).enumerate() {
                let at = offset + element * stride;
                for (c, slot) in out.iter_mut().enumerate() {
                    let start = at + c * component_bytes;
                    *slot = convert(
                        &bytes[start..start + component_bytes],
                        component,
                        normalized,
                    );
                }
            }
        }
        if let Some(sparse) = &accessor.sparse {
            self.apply_sparse(
                index,
                sparse,
                count,
                components,
                component,
                &mut values,
                &convert,
            )?;
        }
        Ok(values)
    }

    #[allow(clippy::too_many_arguments)]
    fn apply_sparse<T: Copy>(
        &mut self,
        index: usize,
        sparse: &json::accessor::sparse::Sparse,
        count: usize,
        components: usize,
        component: ComponentType,
        values: &mut [T],
        convert: &impl Fn(&[u8], ComponentType, bool) -> T,
    ) -> Result<(), GltfError> {
        let file = self.file;
        let sparse_count = sparse.count.0 as usize;
        if sparse_count > count {
            return Err(accessor_error(
                file,
                index,
                format!("sparse count {sparse_count} exceeds its count {count}"),
            ));
        }
        let Checked::Valid(index_type) = sparse.indices.component_type else {
            return Err(accessor_error(
                file,
                index,
                "sparse indices have an invalid componentType",
            ));
        };
        let index_bytes = index_type.0.size();
        let (bytes, _) = self.view(sparse.indices.buffer_view.value())?;
        let start = sparse.indices.byte_offset.0 as usize;
        let indices: Vec<usize> = bytes
            .get(start..)
            .and_then(|b| b.get(..sparse_count * index_bytes))
            .ok_or_else(|| {
                accessor_error(file, index, "sparse indices do not fit their buffer view")
            })?
            .chunks_exact(index_bytes)
            .map(|b| match index_bytes {
                1 => usize::from(b[0]),
                2 => usize::from(u16::from_le_bytes([b[0], b[1]])),
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
            })
            .collect();
        if let Some(&bad) = indices.iter().find(|&&i| i >= count) {
            return Err(accessor_error(
                file,
                index,
                format!("sparse index {bad} is past its count {count}"),
            ));
        }
        let element_bytes = component.size() * components;
        let (bytes, _) = self.view(sparse.values.buffer_view.value())?;
        let start = sparse.values.byte_offset.0 as usize;
        let data = bytes
            .get(start..)
            .and_then(|b| b.get(..sparse_count * element_bytes))
            .ok_or_else(|| {
                accessor_error(file, index, "sparse values do not fit their buffer view")
            })?;
        for (target, element) in indices.iter().zip(data.chunks_exact(element_bytes)) {
            for (c, bytes) in element.chunks_exact(component.size()).enumerate() {
                values[target * components + c] = convert(bytes, component, false);
            }
        }
        Ok(())
    }
}

fn accessor_error(file: &Path, accessor: usize, reason: impl Into<String>) -> GltfError {
    GltfError::Accessor {
        file: file.to_path_buf(),
        accessor,
        reason: reason.into(),
    }
}

const ALL_COMPONENTS: [ComponentType; 6] = [
    ComponentType::I8,
    ComponentType::U8,
    ComponentType::I16,
    ComponentType::U16,
    ComponentType::U32,
    ComponentType::F32,
];

/// One component to f32; normalized integers map to [0, 1] or [-1, 1] as glTF specifies.
fn convert_f32(bytes: &[u8], component: ComponentType, normalized: bool) -> f32 {
    match component {
        ComponentType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        ComponentType::I8 => {
            let v = f32::from(bytes[0] as i8);
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        ComponentType::U8 => {
            let v = f32::from(bytes[0]);
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        ComponentType::I16 => {
            let v = f32::from(i16::from_le_bytes([bytes[0], bytes[1]]));
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        ComponentType::U16 => {
            let v = f32::from(u16::from_le_bytes([bytes[0], bytes[1]]));
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        ComponentType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
    }
}

/// `decoded` (a percent-decoded relative URI) resolved against `base_dir`, if it stays inside
/// `base_dir` or a subfolder of it; else why not.
///
/// Two checks, because each misses what the other catches: first lexically (absolute paths,
/// drive or UNC prefixes, and `..` components climbing above the folder are refused before
/// the file system is touched, so the refusal does not depend on what exists outside), then
/// after [`std::fs::canonicalize`] of both folder and target (symlinks, including a symlinked
/// subfolder, that lead outside). A target that does not exist passes to the caller, whose
/// read then names it as missing.
fn contained_path(base_dir: &Path, decoded: &str) -> Result<PathBuf, UriError> {
    use std::path::Component;
    let relative = Path::new(decoded);
    let mut depth = 0usize;
    for component in relative.components() {
        match component {
            Component::Prefix(_) | Component::RootDir => {
                return Err(UriError::Outside("it is an absolute path".into()));
            }
            Component::ParentDir => {
                depth = depth.checked_sub(1).ok_or_else(|| {
                    UriError::Outside(
                        "its `..` components climb above the glTF file's folder".into(),
                    )
                })?;
            }
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
        }
    }
    // Windows reads a backslash as a separator too: a leading one is a rooted path there.
    if decoded.starts_with('\\') {
        return Err(UriError::Outside("it is an absolute path".into()));
    }
    let base_dir = if base_dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        base_dir
    };
    let path = base_dir.join(relative);
    let Ok(target) = std::fs::canonicalize(&path) else {
        return Ok(path);
    };
    let folder =
        std::fs::canonicalize(base_dir).map_err(|e| UriError::Io(base_dir.to_path_buf(), e))?;
    if target.starts_with(&folder) {
        Ok(target)
    } else {
        Err(UriError::Outside(format!(
            "it resolves (through a symlink) to `{}`",
            target.display()
        )))
    }
}

/// Decodes `%XX` escapes (URIs in glTF are percent-encoded); malformed escapes stay as they are.
fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes_decode_and_bad_ones_survive() {
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
        assert_eq!(percent_decode("100%"), "100%");
        assert_eq!(percent_decode("x%2"), "x%2");
        assert_eq!(percent_decode("%zz"), "%zz");
    }

    #[test]
    fn normalized_integers_follow_the_spec() {
        assert_eq!(convert_f32(&[255], ComponentType::U8, true), 1.0);
        assert_eq!(convert_f32(&[0x80], ComponentType::I8, true), -1.0);
        assert_eq!(convert_f32(&[7], ComponentType::U8, false), 7.0);
        assert_eq!(
            convert_f32(&1.5f32.to_le_bytes(), ComponentType::F32, false),
            1.5
        );
    }
}
