//! Atomic file output.
//!
//! [`write_atomic`] writes into a [`tempfile::NamedTempFile`] created in the destination's own
//! directory (so the final rename stays on one file system and is atomic) and renames it over
//! the destination only when the writer closure, the flush and the sync all succeeded. On any
//! failure the temporary file is removed and the destination is left untouched: a failed run
//! never leaves a half-written output, and no temporary files stay behind.

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::ReportError;

/// The directory a destination file lives in (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Checks that `path` can be an output file: it must have a file name, must not be an
/// existing directory, its parent directory must exist, and a file must be creatable there
/// (checked by creating and removing a temporary file). Meant for the CLI to fail before it
/// simulates rather than after.
pub fn check_writable(path: impl AsRef<Path>) -> Result<(), ReportError> {
    let path = path.as_ref();
    let dir = preflight(path)?;
    let tmp = temp_file(path, &dir)?;
    tmp.close().map_err(|e| ReportError::io(path, e))
}

/// The checks shared by [`check_writable`] and [`write_atomic`]; returns the parent directory.
fn preflight(path: &Path) -> Result<PathBuf, ReportError> {
    if path.is_dir() {
        return Err(ReportError::IsDir {
            path: path.to_path_buf(),
        });
    }
    if path.file_name().is_none() {
        return Err(ReportError::io(
            path,
            io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"),
        ));
    }
    let dir = parent_dir(path);
    if !dir.is_dir() {
        return Err(ReportError::MissingDir {
            path: path.to_path_buf(),
            dir,
        });
    }
    Ok(dir)
}

/// Creates the temporary file for `path` in `dir`, named after the destination
/// (`.name.XXXXXX.tmp`), with the ordinary `0666 & !umask` permissions rather than
/// tempfile's private `0600`.
fn temp_file(path: &Path, dir: &Path) -> Result<tempfile::NamedTempFile, ReportError> {
    let prefix = format!(
        ".{}.",
        path.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    );
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir).map_err(|e| ReportError::io(path, e))
}

/// Writes a file atomically: `write` gets a buffered writer onto a temporary file next to
/// `path`; the temporary file is synced and renamed to `path` only if `write` returns `Ok`.
/// Otherwise (or if flushing, syncing or renaming fails) the temporary file is deleted and an
/// existing `path` keeps its old content. Errors name `path`.
pub fn write_atomic<F>(path: impl AsRef<Path>, write: F) -> Result<(), ReportError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let path = path.as_ref();
    let dir = preflight(path)?;
    let err = |e| ReportError::io(path, e);
    let mut tmp = temp_file(path, &dir)?;
    {
        let mut w = BufWriter::with_capacity(1 << 16, tmp.as_file_mut());
        write(&mut w).map_err(err)?;
        w.flush().map_err(err)?;
    }
    tmp.as_file().sync_all().map_err(err)?;
    tmp.persist(path).map_err(|e| err(e.error))?;
    Ok(())
}

/// [`write_atomic`] of a whole string.
pub fn write_string_atomic(path: impl AsRef<Path>, content: &str) -> Result<(), ReportError> {
    write_atomic(path, |w| w.write_all(content.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn successful_write_creates_the_file_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_atomic(&p, |w| {
            writeln!(w, "hello")?;
            write!(w, "world")
        })
        .unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "hello\nworld");
        assert_eq!(entries(dir.path()), vec!["out.txt".to_string()]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = fs::metadata(&p).unwrap().permissions().mode();
            assert_ne!(
                mode & 0o044,
                0,
                "not the private 0600 of a temp file: {mode:o}"
            );
        }
    }

    #[test]
    fn failed_write_leaves_no_file_and_no_temp_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.csv");
        let e = write_atomic(&p, |w| {
            w.write_all(b"partial,content\n")?;
            Err(io::Error::other("simulation failed"))
        })
        .unwrap_err();
        assert!(!p.exists());
        assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
        let msg = e.to_string();
        assert!(
            msg.contains("out.csv") && msg.contains("simulation failed"),
            "{msg}"
        );
    }

    #[test]
    fn failed_write_keeps_the_old_content() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("summary.json");
        write_string_atomic(&p, "old").unwrap();
        let _ = write_atomic(&p, |w| {
            w.write_all(b"new but broken")?;
            Err(io::Error::other("boom"))
        })
        .unwrap_err();
        assert_eq!(fs::read_to_string(&p).unwrap(), "old");
        write_string_atomic(&p, "new").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "new");
        assert_eq!(entries(dir.path()), vec!["summary.json".to_string()]);
    }

    #[test]
    fn missing_directory_and_directory_destinations_are_rejected_naming_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no_such_dir").join("plot.svg");
        let e = check_writable(&p).unwrap_err();
        assert!(matches!(e, ReportError::MissingDir { .. }));
        assert!(e.to_string().contains("plot.svg"), "{e}");
        assert!(write_string_atomic(&p, "x").is_err());
        assert!(!p.exists());

        let e = check_writable(dir.path()).unwrap_err();
        assert!(matches!(e, ReportError::IsDir { .. }), "{e}");

        let ok = dir.path().join("fine.json");
        check_writable(&ok).unwrap();
        assert!(!ok.exists());
        assert!(entries(dir.path()).is_empty());
    }
}
