//! Stage 2: the bytes of every buffer, and URI resolution (shared with the image stage).

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use super::files::{Excess, FileError, read_bounded};
use super::{LoadLimits, SceneError};

/// Where external files may be read from, and how much of them.
pub(super) struct Files<'a> {
    /// The folder relative URIs are resolved against (`None`: loaded from memory, no files).
    pub base_dir: Option<&'a Path>,
    /// The limits (the image limit, whether files outside `base_dir` may be read).
    pub limits: &'a LoadLimits,
}

/// Every buffer's bytes, indexed like the document's buffers. The GLB `BIN` chunk is borrowed
/// from the input; data URIs and files are owned.
pub(super) type Buffers<'a> = Vec<Cow<'a, [u8]>>;

/// Why the bytes behind a URI could not be had.
pub(super) enum UriError {
    /// A file could not be read.
    Io {
        /// The path the URI resolved to.
        path: PathBuf,
        /// Why.
        error: FileError,
    },
    /// The file lies outside the scene's folder, and that is not allowed.
    Outside {
        /// The canonical path the URI resolved to.
        path: PathBuf,
        /// The scene's folder, canonical; `None` when loaded from memory.
        folder: Option<PathBuf>,
    },
    /// The URI itself is unusable (bad base64, unsupported scheme, no base directory).
    Bad(String),
}

impl UriError {
    /// The [`SceneError::OutsideFolder`] for an [`UriError::Outside`] named by `what`.
    pub fn outside(
        file: &str,
        what: String,
        uri: &str,
        path: PathBuf,
        folder: Option<PathBuf>,
    ) -> SceneError {
        SceneError::OutsideFolder {
            file: file.to_owned(),
            what: format!("{what}, uri {:?}", short_uri(uri)),
            path,
            folder: folder
                .unwrap_or_else(|| PathBuf::from("(none: the scene was loaded from memory)")),
        }
    }
}

/// Reads every buffer: a buffer without a URI is the GLB `BIN` chunk, a `data:` URI is decoded
/// (base64), anything else is a file relative to `base_dir`, read up to its `byteLength` (bytes
/// past it are never read). Each must hold at least `byteLength` bytes.
pub(super) fn resolve<'a>(
    document: &gltf::Document,
    blob: Option<&'a [u8]>,
    files: &Files<'_>,
    file: &str,
) -> Result<Buffers<'a>, SceneError> {
    let mut blob = blob;
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let index = buffer.index();
        let data: Cow<'a, [u8]> = match buffer.source() {
            gltf::buffer::Source::Bin => match blob.take() {
                Some(bin) => Cow::Borrowed(bin),
                None => {
                    return Err(SceneError::BadBuffer {
                        file: file.to_owned(),
                        buffer: index,
                        reason: "it has no uri, and the file has no (unclaimed) GLB BIN chunk"
                            .to_owned(),
                    });
                }
            },
            gltf::buffer::Source::Uri(uri) => {
                match read_uri(uri, files, buffer.length() as u64, Excess::Ignore) {
                    Ok(bytes) => Cow::Owned(bytes),
                    Err(UriError::Io { path, error }) => {
                        return Err(SceneError::MissingBuffer {
                            file: file.to_owned(),
                            buffer: index,
                            uri: short_uri(uri),
                            path,
                            error,
                        });
                    }
                    Err(UriError::Outside { path, folder }) => {
                        return Err(UriError::outside(
                            file,
                            format!("buffer {index}"),
                            uri,
                            path,
                            folder,
                        ));
                    }
                    Err(UriError::Bad(reason)) => {
                        return Err(SceneError::BadBuffer {
                            file: file.to_owned(),
                            buffer: index,
                            reason,
                        });
                    }
                }
            }
        };
        if data.len() < buffer.length() {
            return Err(SceneError::BufferTooShort {
                file: file.to_owned(),
                buffer: index,
                expected: buffer.length(),
                actual: data.len(),
            });
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// The bytes of buffer view `view`, or why its range does not fit its buffer.
pub(super) fn view_bytes<'b>(
    view: &gltf::buffer::View,
    buffers: &'b [Cow<'_, [u8]>],
) -> Result<&'b [u8], String> {
    let buffer = view.buffer().index();
    let data = buffers.get(buffer).ok_or_else(|| {
        format!(
            "buffer view {} names a missing buffer {buffer}",
            view.index()
        )
    })?;
    let start = view.offset();
    let end = start.checked_add(view.length());
    end.and_then(|end| data.get(start..end)).ok_or_else(|| {
        format!(
            "buffer view {} (bytes {start}..{}) runs past the end of buffer {buffer} ({} bytes)",
            view.index(),
            start as u128 + view.length() as u128,
            data.len()
        )
    })
}

/// The bytes behind a URI: a `data:` URI (base64 or percent-encoded), a `file:` URI, or a
/// percent-encoded path relative to `files.base_dir`. A file must be a regular file
/// (`files` module), inside the scene's folder unless `files.limits.allow_outside_files`, and
/// is read up to `limit` bytes (a longer one is refused with [`Excess::Refuse`], read in part
/// with [`Excess::Ignore`]).
pub(super) fn read_uri(
    uri: &str,
    files: &Files<'_>,
    limit: u64,
    excess: Excess,
) -> Result<Vec<u8>, UriError> {
    let base_dir = files.base_dir;
    let path = match scheme(uri) {
        Some(scheme) if scheme.eq_ignore_ascii_case("data") => return decode_data_uri(uri),
        Some(scheme) if scheme.eq_ignore_ascii_case("file") => {
            let rest = &uri[scheme.len() + 1..];
            PathBuf::from(percent_decode_path(
                rest.strip_prefix("//").unwrap_or(rest),
            )?)
        }
        Some(scheme) => {
            return Err(UriError::Bad(format!(
                "unsupported URI scheme {scheme:?} in {}; only data:, file: and relative \
                 paths are read",
                short_uri(uri)
            )));
        }
        None => {
            let Some(base_dir) = base_dir else {
                return Err(UriError::Bad(format!(
                    "it refers to the external file {uri:?}, but the scene was loaded from \
                     memory with no base directory"
                )));
            };
            base_dir.join(percent_decode_path(uri)?)
        }
    };
    let path = if files.limits.allow_outside_files {
        path
    } else {
        inside_folder(&path, base_dir)?
    };
    read_bounded(&path, limit, excess).map_err(|error| UriError::Io { path, error })
}

/// `path` canonicalised, if it lies inside `base_dir` (canonicalised too, so that neither `..`
/// nor a symlink can lead out of it).
fn inside_folder(path: &Path, base_dir: Option<&Path>) -> Result<PathBuf, UriError> {
    let io = |path: &Path, e: std::io::Error| UriError::Io {
        path: path.to_owned(),
        error: FileError::Io(e),
    };
    let Some(base_dir) = base_dir else {
        return Err(UriError::Outside {
            path: path.to_owned(),
            folder: None,
        });
    };
    let canonical = path.canonicalize().map_err(|e| io(path, e))?;
    let folder = base_dir.canonicalize().map_err(|e| io(base_dir, e))?;
    if canonical.starts_with(&folder) {
        Ok(canonical)
    } else {
        Err(UriError::Outside {
            path: canonical,
            folder: Some(folder),
        })
    }
}

/// A URI as messages show it: data URIs are cut after their header.
pub(in crate::scene) fn short_uri(uri: &str) -> String {
    match scheme(uri) {
        Some(scheme) if scheme.eq_ignore_ascii_case("data") => {
            let header = uri.split(',').next().unwrap_or(uri);
            format!("{}…", header.chars().take(64).collect::<String>())
        }
        _ => uri.to_owned(),
    }
}

/// The URI's scheme (RFC 3986: a letter, then letters, digits, `+`, `-`, `.`, then `:`), if it
/// has one. Single letters are taken for Windows drive letters, not schemes.
fn scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    let valid = first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
    (valid && scheme.len() > 1).then_some(scheme)
}

/// Decodes `data:[<media type>][;base64],<data>`.
fn decode_data_uri(uri: &str) -> Result<Vec<u8>, UriError> {
    let rest = &uri[5..];
    let Some((header, payload)) = rest.split_once(',') else {
        return Err(UriError::Bad(format!(
            "the data URI {} has no ',' before its data",
            short_uri(uri)
        )));
    };
    // Both decodings are no longer than their text, which is part of the file already read.
    if header.to_ascii_lowercase().ends_with(";base64") {
        base64::decode(payload.trim_end()).map_err(|e| {
            UriError::Bad(format!(
                "the data URI {} is not valid base64: {e}",
                short_uri(uri)
            ))
        })
    } else {
        Ok(percent_decode(payload))
    }
}

/// Percent-decodes a path and checks that it is UTF-8.
fn percent_decode_path(path: &str) -> Result<String, UriError> {
    String::from_utf8(percent_decode(path)).map_err(|_| {
        UriError::Bad(format!(
            "the URI {path:?} is not UTF-8 after percent-decoding"
        ))
    })
}

/// Replaces `%XX` escapes by their bytes; a `%` not followed by two hex digits stays as is.
fn percent_decode(text: &str) -> Vec<u8> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let escaped = match (bytes[i], bytes.get(i + 1), bytes.get(i + 2)) {
            (b'%', Some(&h), Some(&l)) => hex(h).zip(hex(l)).map(|(h, l)| h * 16 + l),
            _ => None,
        };
        match escaped {
            Some(byte) => {
                out.push(byte);
                i += 3;
            }
            None => {
                out.push(bytes[i]);
                i += 1;
            }
        }
    }
    out
}

/// The value of one hex digit.
fn hex(c: u8) -> Option<u8> {
    (c as char).to_digit(16).map(|d| d as u8)
}
