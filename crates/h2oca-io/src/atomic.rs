use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::{IoError, Result};

/// Writes `text` to `path` atomically (see [`write_atomic`]).
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))
}

/// Writes `path` through a temporary file in the same folder, renamed over `path` only once
/// `write` has succeeded and the data is flushed: readers see the old file or the whole new one.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<()> {
    let mut tmp = temporary_beside(path)?;
    {
        let mut out = BufWriter::new(tmp.as_file_mut());
        write(&mut out)
            .and_then(|()| out.flush())
            .map_err(|e| IoError::io(path, e))?;
    }
    // A temporary file is private (0600); the result is an ordinary file.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| IoError::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| IoError::io(path, e))?;
    tmp.persist(path).map_err(|e| IoError::io(path, e.error))?;
    Ok(())
}

/// Checks that `path` can be written (its folder exists and takes a new file), so that a
/// command can refuse an unwritable output before it starts its work.
pub fn check_writable(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(IoError::io(
            path,
            std::io::Error::other("it is a folder, expected a file name"),
        ));
    }
    temporary_beside(path).map(drop)
}

/// A temporary file in `path`'s folder, removed when dropped.
fn temporary_beside(path: &Path) -> Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        let why = if dir.exists() {
            format!("{} is not a folder", dir.display())
        } else {
            format!("the folder {} does not exist", dir.display())
        };
        return Err(IoError::io(path, std::io::Error::other(why)));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| {
            let why = format!("cannot create a file in {}: {}", dir.display(), e.kind());
            IoError::io(path, std::io::Error::new(e.kind(), why))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.bin");
        std::fs::write(&target, b"old").unwrap();
        let err = write_atomic(&target, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("out.bin"), "{err}");
        assert_eq!(std::fs::read(&target).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn successful_write_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.bin");
        write_atomic(&target, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn unwritable_folder_names_the_file() {
        let err = write_atomic(Path::new("/nonexistent-dir/x.npz"), |_| Ok(())).unwrap_err();
        let err = err.to_string();
        assert!(err.contains("/nonexistent-dir/x.npz"), "{err}");
        assert!(
            err.contains("the folder /nonexistent-dir does not exist"),
            "{err}"
        );
    }

    #[test]
    fn check_writable_refuses_what_write_atomic_would_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain");
        std::fs::write(&file, b"x").unwrap();
        check_writable(&dir.path().join("out.npz")).unwrap();
        let under_file = file.join("out.npz");
        let err = check_writable(&under_file).unwrap_err().to_string();
        assert!(err.contains("plain is not a folder"), "{err}");
        let err = check_writable(dir.path()).unwrap_err().to_string();
        assert!(err.contains("expected a file name"), "{err}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
