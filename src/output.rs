//! Every file ommscope writes goes through here, so that no command can leave a truncated file
//! where a good one was.
//!
//! **The guarantee.** [`write_atomic`] writes into a temporary file in the target's own folder
//! (`.NAME.tmp-PID-N`, created exclusively, so two writers never share one), flushes it,
//! `fsync`s it and only then renames it over `NAME` (one `rename(2)`, atomic on one file
//! system), then `fsync`s the folder. Until the rename, `NAME` is untouched; on any error
//! before it (the closure's, a full disk, a file-size limit, a failed sync) the temporary file
//! is removed and the error returned. So a reader sees the old file or the complete new one,
//! never a mix. A replaced file keeps its permission bits. A symbolic link at `NAME` is
//! followed: its target is replaced, the link stays. A process killed outright (SIGKILL, a
//! power cut) mid-write can leave its `.NAME.tmp-*` behind, never a partial `NAME`. The
//! guarantee is per file: `eval` replaces its JSON, CSV and PNGs one by one.
//!
//! **Checks before the work.** [`check_target`] says up front whether a path can be written
//! (not a folder or a device, its folder exists and is writable) without creating anything;
//! [`check_extension`] and [`ImageKind::from_path`] refuse extensions a command cannot write;
//! [`refuse_overwriting_input`] keeps a command from writing over the scene it reads.
//!
//! Errors name the path once and the cause once, in their `Display` (they expose no
//! `source()`, so an `anyhow` chain prints the cause a single time).
//!
//! Cost: one extra `fsync` of the file and one of its folder per output, and the whole new
//! file on disk beside the old one until the rename.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why an output could not be written (or would not be).
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An I/O step failed; `step` says which when it is not the writing itself.
    #[error("cannot write {}: {step}{cause}", path.display())]
    Io {
        /// The file that was to be written.
        path: PathBuf,
        /// `""` for the writing, else e.g. `"creating a temporary file: "`.
        step: &'static str,
        /// The operating system's reason.
        cause: io::Error,
    },
    /// The path cannot take a file: a folder, a device, a missing or read-only folder.
    #[error("cannot write {}: {why}", path.display())]
    Target {
        /// The path.
        path: PathBuf,
        /// Why not.
        why: String,
    },
    /// The command cannot write files with this extension.
    #[error("cannot write {}: {found}; the extension must be {accepted}", path.display())]
    Extension {
        /// The path.
        path: PathBuf,
        /// `"no extension"` or `"a .EXT file"`.
        found: String,
        /// The accepted extensions, e.g. `".png, .jpg or .jpeg"`.
        accepted: String,
    },
    /// The output is the scene the command reads.
    #[error("{} is the input scene; {why}", path.display())]
    OverwritesInput {
        /// The output path as given.
        path: PathBuf,
        /// What would allow it, or why nothing can.
        why: String,
    },
    /// Encoding an image failed (before anything was written).
    #[error("cannot write {}: encoding the image: {cause}", path.display())]
    Encode {
        /// The image's path.
        path: PathBuf,
        /// The encoder's reason.
        cause: String,
    },
}

/// Temporary files made by this process so far (the `N` of `.NAME.tmp-PID-N`).
static TEMPORARIES: AtomicU64 = AtomicU64::new(0);

/// The prefix every temporary file of `name` starts with: `.NAME.tmp-`.
pub fn temporary_prefix(name: &std::ffi::OsStr) -> String {
    format!(".{}.tmp-", name.to_string_lossy())
}

/// The folder a path's file lives in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

/// A symbolic link at `path` resolved to its target (so the link survives the rename);
/// anything else (including a dangling link) as given.
fn resolve(path: &Path) -> PathBuf {
    match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => fs::canonicalize(path).unwrap_or(path.to_owned()),
        _ => path.to_owned(),
    }
}

/// Writes `path` atomically (module docs): `write` gets a buffered writer onto a temporary
/// file beside `path`, which replaces `path` only once `write` returned `Ok` and the data is on
/// disk. On any error `path` is left as it was and no temporary file remains.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), OutputError> {
    let target = resolve(path);
    let io_err = |step: &'static str| {
        let path = path.to_owned();
        move |cause: io::Error| OutputError::Io { path, step, cause }
    };
    let name = target.file_name().ok_or_else(|| OutputError::Target {
        path: path.to_owned(),
        why: "the path names no file".to_owned(),
    })?;
    let dir = folder_of(&target);
    let (temp, file) =
        create_temporary(dir, name).map_err(io_err("creating a temporary file: "))?;
    // Removes the temporary file on every way out before the rename (errors, a panic in
    // `write`).
    let temp = Temporary(Some(temp));
    let mut out = BufWriter::new(file);
    write(&mut out).map_err(io_err(""))?;
    let file = out.into_inner().map_err(|e| io_err("")(e.into_error()))?;
    file.sync_all().map_err(io_err("syncing: "))?;
    drop(file);
    if let Ok(old) = fs::metadata(&target) {
        // Keep the replaced file's permission bits (best effort: a failure changes only the
        // mode of the file about to be published).
        let _ = fs::set_permissions(temp.path(), old.permissions());
    }
    fs::rename(temp.path(), &target).map_err(io_err("renaming the temporary file into place: "))?;
    temp.published();
    // The rename is durable once the folder is synced; a folder that cannot be opened or
    // synced (some file systems) still holds the complete new file.
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// A temporary file that is removed when dropped, unless it was renamed into place.
struct Temporary(Option<PathBuf>);

impl Temporary {
    fn path(&self) -> &Path {
        self.0.as_deref().unwrap_or(Path::new(""))
    }

    /// It is the target now: nothing to remove.
    fn published(mut self) {
        self.0 = None;
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if let Some(path) = self.0.take() {
            let _ = fs::remove_file(path);
        }
    }
}

/// [`write_atomic`] of a finished byte buffer.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Creates `.NAME.tmp-PID-N` in `dir` exclusively (never opening someone else's file).
fn create_temporary(dir: &Path, name: &std::ffi::OsStr) -> io::Result<(PathBuf, File)> {
    let prefix = temporary_prefix(name);
    loop {
        let n = TEMPORARIES.fetch_add(1, Ordering::Relaxed);
        let temp = dir.join(format!("{prefix}{}-{n}", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(file) => return Ok((temp, file)),
            // A stale file of an earlier process with our PID: take the next N.
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && n < u64::MAX => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Whether `path` can take a file written by [`write_atomic`], checked without creating
/// anything: it is not a folder, a device, a FIFO or a socket (an existing file there is
/// replaced), and its folder exists and is writable.
pub fn check_target(path: &Path) -> Result<(), OutputError> {
    let bad = |why: String| OutputError::Target {
        path: path.to_owned(),
        why,
    };
    let target = resolve(path);
    if target.file_name().is_none() {
        return Err(bad("the path names no file".to_owned()));
    }
    match fs::metadata(&target) {
        Ok(m) if m.is_dir() => return Err(bad("it is a folder".to_owned())),
        Ok(m) if !m.is_file() => {
            return Err(bad(
                "it is a device, FIFO or socket, not a regular file".to_owned()
            ));
        }
        _ => {}
    }
    check_folder(folder_of(&target)).map_err(bad)
}

/// Whether `dir` is an existing, writable folder (checked without creating anything).
pub fn check_folder(dir: &Path) -> Result<(), String> {
    match fs::metadata(dir) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(format!("the folder {} does not exist", dir.display()));
        }
        Err(e) => return Err(format!("the folder {}: {e}", dir.display())),
        Ok(m) if !m.is_dir() => return Err(format!("{} is not a folder", dir.display())),
        Ok(_) => {}
    }
    if !folder_writable(dir) {
        return Err(format!("the folder {} is not writable", dir.display()));
    }
    Ok(())
}

#[cfg(unix)]
fn folder_writable(dir: &Path) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: `c` is a valid NUL-terminated path that outlives the call.
    unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) == 0 }
}

#[cfg(not(unix))]
fn folder_writable(dir: &Path) -> bool {
    fs::metadata(dir).is_ok_and(|m| !m.permissions().readonly())
}

/// The lower-case extension of `path` if it is one of `accepted` (lower-case, without dots),
/// else an error naming the extension found and the accepted ones.
pub fn check_extension(path: &Path, accepted: &[&str]) -> Result<String, OutputError> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase());
    match ext {
        Some(e) if accepted.contains(&e.as_str()) => Ok(e),
        found => Err(OutputError::Extension {
            path: path.to_owned(),
            found: match found {
                None => "no extension".to_owned(),
                Some(e) => format!("a .{e} file"),
            },
            accepted: one_of(accepted),
        }),
    }
}

/// `.a`, `.a or .b`, `.a, .b or .c`.
fn one_of(accepted: &[&str]) -> String {
    let dotted: Vec<String> = accepted.iter().map(|e| format!(".{e}")).collect();
    match dotted.split_last() {
        None => "none".to_owned(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// The image formats ommscope writes (the `image` crate's `png` and `jpeg` features).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// `.png`: 8-bit RGB or RGBA.
    Png,
    /// `.jpg` / `.jpeg`: 8-bit RGB (an alpha channel is dropped: JPEG has none).
    Jpeg,
}

impl ImageKind {
    /// The extensions accepted, lower-case.
    pub const EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

    /// The format `path`'s extension names, or an error naming the accepted ones.
    pub fn from_path(path: &Path) -> Result<ImageKind, OutputError> {
        match check_extension(path, &Self::EXTENSIONS)?.as_str() {
            "png" => Ok(ImageKind::Png),
            _ => Ok(ImageKind::Jpeg),
        }
    }
}

/// Encodes `image` in the format `path`'s extension names (RGB for JPEG) into memory, then
/// writes it with [`write_bytes_atomic`]. Nothing is written when encoding fails.
pub fn write_image(path: &Path, image: &image::DynamicImage) -> Result<(), OutputError> {
    let kind = ImageKind::from_path(path)?;
    let mut bytes = io::Cursor::new(Vec::new());
    let encoded = match kind {
        ImageKind::Png => image.write_to(&mut bytes, image::ImageFormat::Png),
        ImageKind::Jpeg => image::DynamicImage::ImageRgb8(image.to_rgb8())
            .write_to(&mut bytes, image::ImageFormat::Jpeg),
    };
    encoded.map_err(|e| OutputError::Encode {
        path: path.to_owned(),
        cause: e.to_string(),
    })?;
    write_bytes_atomic(path, bytes.get_ref())
}

/// Whether two paths name the same existing file: equal canonical paths (so `./X.glb`,
/// `X.glb` and a symbolic link to it agree), or on Unix the same device and inode (hard
/// links). A path that does not exist is no file's.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if let (Ok(ca), Ok(cb)) = (fs::canonicalize(a), fs::canonicalize(b))
        && ca == cb
    {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (fs::metadata(a), fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    false
}

/// Refuses an output that is the input scene `input` (a path, or `builtin`, which is no
/// file). Writing over the input is allowed only when the output is glTF (`output_is_gltf`)
/// and the user said so (`allowed`, the command's `--overwrite-input`).
pub fn refuse_overwriting_input(
    input: &str,
    output: &Path,
    output_is_gltf: bool,
    allowed: bool,
) -> Result<(), OutputError> {
    if input == "builtin" || !same_file(Path::new(input), output) {
        return Ok(());
    }
    if output_is_gltf && allowed {
        return Ok(());
    }
    let why = if output_is_gltf {
        "pass --overwrite-input to replace it".to_owned()
    } else {
        "this command's output is not glTF, so it never writes over its input: choose another --out"
            .to_owned()
    };
    Err(OutputError::OverwritesInput {
        path: output.to_owned(),
        why,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ommscope-output-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// Names in `dir` other than `keep`.
    fn others(dir: &Path, keep: &[&str]) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !keep.contains(&n.as_str()))
            .collect()
    }

    #[test]
    fn an_error_in_the_closure_leaves_the_old_file_and_no_temporary() {
        let d = folder("closure-error");
        let path = d.join("out.bin");
        fs::write(&path, b"the good file").unwrap();
        let e = write_atomic(&path, |w| {
            w.write_all(&[7; 100_000])?;
            Err(io::Error::other("the encoder gave up"))
        })
        .unwrap_err();
        assert_eq!(fs::read(&path).unwrap(), b"the good file");
        assert_eq!(others(&d, &["out.bin"]), Vec::<String>::new());
        let text = e.to_string();
        assert!(
            text.contains("out.bin") && text.contains("the encoder gave up"),
            "{text}"
        );
        assert_eq!(text.matches("out.bin").count(), 1, "{text}");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_panic_in_the_closure_leaves_the_old_file_and_no_temporary() {
        let d = folder("closure-panic");
        let path = d.join("out.bin");
        fs::write(&path, b"the good file").unwrap();
        let caught = std::panic::catch_unwind(|| {
            let _ = write_atomic(&path, |w| {
                w.write_all(&[7; 100_000])?;
                panic!("a bug in the encoder");
            });
        });
        assert!(caught.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"the good file");
        assert_eq!(others(&d, &["out.bin"]), Vec::<String>::new());
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn success_replaces_the_file_and_keeps_its_mode() {
        let d = folder("success");
        let path = d.join("out.bin");
        fs::write(&path, b"old").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).unwrap();
        }
        write_bytes_atomic(&path, b"the new contents").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"the new contents");
        assert_eq!(others(&d, &["out.bin"]), Vec::<String>::new());
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o640);
        }
        // A new file, too.
        write_bytes_atomic(&d.join("new.bin"), b"fresh").unwrap();
        assert_eq!(fs::read(d.join("new.bin")).unwrap(), b"fresh");
        let _ = fs::remove_dir_all(&d);
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_keeps_pointing_at_the_new_contents() {
        let d = folder("symlink");
        fs::write(d.join("real.bin"), b"old").unwrap();
        std::os::unix::fs::symlink("real.bin", d.join("link.bin")).unwrap();
        write_bytes_atomic(&d.join("link.bin"), b"new").unwrap();
        assert!(
            fs::symlink_metadata(d.join("link.bin"))
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read(d.join("real.bin")).unwrap(), b"new");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_missing_folder_is_an_error_naming_it_and_leaves_nothing() {
        let d = folder("missing");
        let path = d.join("absent").join("out.bin");
        let e = check_target(&path).unwrap_err().to_string();
        assert!(e.contains("does not exist") && e.contains("absent"), "{e}");
        assert!(write_bytes_atomic(&path, b"x").is_err());
        assert_eq!(others(&d, &[]), Vec::<String>::new());
        assert!(check_target(&d).unwrap_err().to_string().contains("folder"));
        check_target(&d.join("fine.bin")).unwrap();
        assert_eq!(others(&d, &[]), Vec::<String>::new());
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn extensions_are_checked_case_insensitively_with_the_accepted_ones_named() {
        assert_eq!(
            ImageKind::from_path(Path::new("a/B.JPG")).unwrap(),
            ImageKind::Jpeg
        );
        assert_eq!(
            ImageKind::from_path(Path::new("b.png")).unwrap(),
            ImageKind::Png
        );
        let e = ImageKind::from_path(Path::new("c.bmp"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(".bmp") && e.contains(".png, .jpg or .jpeg"),
            "{e}"
        );
        let e = check_extension(Path::new("c"), &["omm"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("no extension") && e.contains(".omm"), "{e}");
    }

    #[test]
    fn a_jpeg_of_an_rgba_image_is_written_as_rgb() {
        let d = folder("jpeg");
        let path = d.join("x.jpg");
        fs::write(&path, b"old").unwrap();
        let img = image::RgbaImage::from_pixel(8, 4, image::Rgba([200, 100, 50, 255]));
        write_image(&path, &image::DynamicImage::ImageRgba8(img)).unwrap();
        let back = image::load_from_memory(&fs::read(&path).unwrap()).unwrap();
        assert_eq!((back.width(), back.height()), (8, 4));
        assert_eq!(back.color(), image::ColorType::Rgb8);
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn the_same_file_is_recognised_through_dot_segments_and_links() {
        let d = folder("same");
        let a = d.join("scene.glb");
        fs::write(&a, b"glTF").unwrap();
        assert!(same_file(&a, &d.join(".").join("scene.glb")));
        assert!(!same_file(&a, &d.join("other.glb")));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&a, d.join("link.glb")).unwrap();
            fs::hard_link(&a, d.join("hard.glb")).unwrap();
            assert!(same_file(&a, &d.join("link.glb")));
            assert!(same_file(&a, &d.join("hard.glb")));
        }
        let input = a.to_str().unwrap();
        let e = refuse_overwriting_input(input, &a, false, true).unwrap_err();
        assert!(e.to_string().contains("not glTF"), "{e}");
        let e = refuse_overwriting_input(input, &a, true, false).unwrap_err();
        assert!(e.to_string().contains("--overwrite-input"), "{e}");
        refuse_overwriting_input(input, &a, true, true).unwrap();
        refuse_overwriting_input("builtin", Path::new("builtin"), false, false).unwrap();
        let _ = fs::remove_dir_all(&d);
    }
}
