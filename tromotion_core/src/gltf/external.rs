//! Reading a `.gltf` file's external buffers from disk, bounded and
//! confined: a buffer is read from a regular file inside the model's folder
//! (no `..`, no absolute path, no device or FIFO), up to its declared
//! `byteLength` and never past the importer's file-size limit, and every
//! failure names the URI and the file.

use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// `%XX` escapes decoded (glTF URIs are URI-encoded: `my%20model.bin`).
fn percent_decode(uri: &str) -> Result<String, String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok()).and_then(|h| u8::from_str_radix(h, 16).ok());
            match hex {
                Some(b) => {
                    out.push(b);
                    i += 3;
                    continue;
                }
                None => return Err("has a '%' not followed by two hex digits".into()),
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out).map_err(|_| "does not decode to UTF-8".to_owned())
}

/// The file `uri` names inside `base`, or why it may not be read
/// (`anywhere`: any file path, `..` and absolute ones too).
fn confined(base: &Path, uri: &str, anywhere: bool) -> Result<PathBuf, String> {
    if uri.contains("://") {
        return Err("is not a relative file path (only files beside the model and data: URIs are read)".into());
    }
    let relative = PathBuf::from(percent_decode(uri)?);
    if anywhere {
        return Ok(base.join(relative));
    }
    for component in relative.components() {
        match component {
            Component::Normal(_) | Component::CurDir => {}
            Component::ParentDir => return Err(format!("leaves the model's folder {} ('..'); keep buffers beside the model or below it, or set ImportOptions::allow_buffers_outside_model_folder", base.display())),
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!("is an absolute path; buffers are read from the model's folder {} only", base.display()))
            }
        }
    }
    Ok(base.join(relative))
}

/// Reads external buffer `uri` of `byte_length` declared bytes from `base`
/// (the model's folder), at most `limit` bytes; `anywhere` lifts the
/// confinement to the folder.
pub(crate) fn read_external_buffer(base: Option<&Path>, uri: &str, byte_length: usize, limit: u64, anywhere: bool) -> Result<Vec<u8>, String> {
    let Some(base) = base else {
        return Err("external buffers need the model's folder (import the file by path, or pass a resolver)".into());
    };
    let path = confined(base, uri, anywhere)?;
    if !anywhere {
        // A symbolic link inside the folder must not lead out of it.
        let (real, real_base) = (path.canonicalize(), base.canonicalize());
        if let (Ok(real), Ok(real_base)) = (&real, &real_base) {
            if !real.starts_with(real_base) {
                return Err(format!("{} resolves to {}, outside the model's folder (a symbolic link); set ImportOptions::allow_buffers_outside_model_folder to read it", path.display(), real.display()));
            }
        }
    }
    // Checked before opening: opening a FIFO for reading blocks until a writer comes.
    let kind = std::fs::metadata(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    if !kind.is_file() {
        return Err(format!("{} is not a regular file (a device, FIFO or folder)", path.display()));
    }
    let file = std::fs::File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let metadata = file.metadata().map_err(|e| format!("{}: {e}", path.display()))?;
    if !metadata.is_file() {
        return Err(format!("{} is not a regular file (a device, FIFO or folder)", path.display()));
    }
    if byte_length as u64 > limit {
        return Err(format!("{}: declared byteLength {byte_length} is over the import limit of {limit} bytes (ImportOptions::max_file_bytes)", path.display()));
    }
    if metadata.len() < byte_length as u64 {
        return Err(format!("{} holds {} bytes, fewer than the buffer's declared byteLength {byte_length}", path.display(), metadata.len()));
    }
    // Exactly the declared length (a file may be longer; nothing past it is read).
    let mut data = Vec::with_capacity(byte_length);
    file.take(byte_length as u64).read_to_end(&mut data).map_err(|e| format!("{}: {e}", path.display()))?;
    if data.len() < byte_length {
        return Err(format!("{} ended after {} of the buffer's {byte_length} bytes", path.display(), data.len()));
    }
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_read_inside_the_folder_up_to_their_length_and_failures_name_the_file() {
        let dir = std::env::temp_dir().join(format!("tromotion-external-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(dir.join("sub/a b.bin"), [1u8, 2, 3, 4, 5, 6]).unwrap();
        // Up to the declared length, not past it.
        assert_eq!(read_external_buffer(Some(&dir), "sub/a%20b.bin", 4, 1 << 20, false).unwrap(), [1, 2, 3, 4]);
        let e = read_external_buffer(Some(&dir), "sub/a%20b.bin", 10, 1 << 20, false).unwrap_err();
        assert!(e.contains("fewer than") && e.contains("a b.bin"), "{e}");
        let e = read_external_buffer(Some(&dir), "missing.bin", 4, 1 << 20, false).unwrap_err();
        assert!(e.contains("missing.bin"), "the file is named: {e}");
        for (uri, needle) in
            [("../x.bin", "leaves the model's folder"), ("/etc/passwd", "absolute"), ("file:///etc/passwd", "not a relative"), ("sub/%zz", "hex digits")]
        {
            let e = read_external_buffer(Some(&dir), uri, 4, 1 << 20, false).unwrap_err();
            assert!(e.contains(needle), "{uri}: {e}");
        }
        let e = read_external_buffer(Some(&dir), "sub", 4, 1 << 20, false).unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        let e = read_external_buffer(Some(&dir), "sub/a%20b.bin", 4, 2, false).unwrap_err();
        assert!(e.contains("over the import limit"), "{e}");
        assert!(read_external_buffer(None, "sub/a%20b.bin", 4, 1 << 20, false).unwrap_err().contains("folder"));
        // The caller may allow more: '..' then reads the file above.
        std::fs::write(dir.join("top.bin"), [9u8; 4]).unwrap();
        assert_eq!(read_external_buffer(Some(&dir.join("sub")), "../top.bin", 4, 1 << 20, true).unwrap(), [9; 4]);
        // A symbolic link inside the folder that leads out of it.
        #[cfg(unix)]
        {
            let link = dir.join("sub/escape.bin");
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink(dir.join("top.bin"), &link).unwrap();
            let e = read_external_buffer(Some(&dir.join("sub")), "escape.bin", 4, 1 << 20, false).unwrap_err();
            assert!(e.contains("outside the model's folder (a symbolic link)"), "{e}");
            assert_eq!(read_external_buffer(Some(&dir.join("sub")), "escape.bin", 4, 1 << 20, true).unwrap(), [9; 4]);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[cfg(unix)]
    #[test]
    fn a_buffer_pointing_at_an_endless_device_or_a_fifo_is_refused_without_reading() {
        // /dev/zero through a symlink inside the folder: not a regular file.
        let dir = std::env::temp_dir().join(format!("tromotion-external-dev-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let link = dir.join("zero.bin");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = read_external_buffer(Some(&dir), "zero.bin", 1 << 30, u64::MAX, false).unwrap_err();
        assert!(e.contains("outside the model's folder"), "{e}");
        let e = read_external_buffer(Some(&dir), "zero.bin", 1 << 30, u64::MAX, true).unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        // A FIFO in the folder: refused before it is opened (opening would
        // wait for a writer forever).
        let fifo = dir.join("pipe.bin");
        let _ = std::fs::remove_file(&fifo);
        if std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            let e = read_external_buffer(Some(&dir), "pipe.bin", 16, 1 << 20, false).unwrap_err();
            assert!(e.contains("not a regular file"), "{e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
