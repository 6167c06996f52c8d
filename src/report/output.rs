//! Output files: where an output really goes, whether it may go there, and writing a run's
//! outputs all together or not at all.
//!
//! - [`OutputTarget::resolve`] follows the path to the file it names: through symlinks (an
//!   output path that is a symlink writes its target, the link stays), and for a file that
//!   does not exist yet, the canonical parent directory plus the file name. A regular (or not
//!   yet existing) file is *replaced*: written to a temporary file `.name.XXXXXX.tmp` in the
//!   resolved file's directory and renamed over it (atomic, on one file system). A device, a
//!   FIFO or a socket is written *in place* (renaming a temporary file onto `/dev/null` would
//!   replace the device with a regular file).
//! - [`check_distinct`] refuses an output that is one of the run's input files or another
//!   output of the same run (same resolved path, or the same file through a hard link),
//!   naming both.
//! - [`OutputBatch`] stages every output first (each into its temporary file, or for an
//!   in-place target an anonymous spool file) and [`OutputBatch::commit`] then writes the
//!   in-place targets and renames every temporary file: a failure while staging leaves no
//!   output at all and every existing destination untouched. Dropping a batch (an error, an
//!   interrupted run unwinding) removes its temporary files.
//!
//! While a batch renames its files it holds an advisory lock (`flock`) on each directory
//! concerned, so that two runs writing the same outputs at once leave the pair of one run,
//! not `--out` of one and `--summary` of the other. A reader that does not lock can still
//! see the pair during the microseconds between two renames (a file system renames one file
//! at a time).
//!
//! [`write_atomic`] is a batch of one.

use std::fs::{self, File};
use std::io::{self, BufWriter, Read, Seek, Write};
use std::path::{Component, Path, PathBuf};

use super::ReportError;

/// How an output is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteMode {
    /// A regular file, or a file that does not exist yet: written to a temporary file in its
    /// directory, renamed over it when complete.
    Replace,
    /// A device, FIFO or socket: opened and written in place (there is nothing to rename onto).
    InPlace,
}

/// An output path, resolved to the file it writes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputTarget {
    /// The path as given (for messages).
    pub given: PathBuf,
    /// The file written: canonical, symlinks followed; for a file that does not exist yet,
    /// the canonical parent directory joined with the file name.
    pub resolved: PathBuf,
    /// How it is written.
    pub mode: WriteMode,
}

/// Symlinks followed at most while resolving a path (as Linux's `ELOOP` limit).
const MAX_LINKS: usize = 40;

/// The directory a file lives in (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `path`'s canonical form when it does not exist: canonical parent + file name.
fn canonical_new(given: &Path, path: &Path) -> Result<PathBuf, ReportError> {
    let name = match path.components().next_back() {
        Some(Component::Normal(n)) => n.to_os_string(),
        _ => {
            return Err(ReportError::io(
                given,
                io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"),
            ))
        }
    };
    let dir = parent_dir(path);
    match fs::canonicalize(&dir) {
        Ok(d) if d.is_dir() => Ok(d.join(name)),
        _ => Err(ReportError::MissingDir {
            path: given.to_path_buf(),
            dir,
        }),
    }
}

impl OutputTarget {
    /// Resolves `path` (see the [module docs](self)). Errors: a directory, a path without a
    /// file name, a missing parent directory, a symlink loop; each names `path`.
    pub fn resolve(path: impl AsRef<Path>) -> Result<OutputTarget, ReportError> {
        let given = path.as_ref();
        if names_a_descriptor(given) {
            // `/dev/stdout`, `/dev/fd/3`: an open descriptor of this process, whatever it
            // is (a pipe, a terminal, a file the shell opened with `>>`): written in place,
            // appending, never replaced.
            return match fs::metadata(given) {
                Ok(m) if m.is_dir() => Err(ReportError::IsDir {
                    path: given.to_path_buf(),
                }),
                Ok(_) => Ok(OutputTarget {
                    given: given.to_path_buf(),
                    resolved: given.to_path_buf(),
                    mode: WriteMode::InPlace,
                }),
                Err(e) => Err(ReportError::io(given, e)),
            };
        }
        match fs::metadata(given) {
            Ok(m) if m.is_dir() => Err(ReportError::IsDir {
                path: given.to_path_buf(),
            }),
            Ok(m) if m.is_file() => Ok(OutputTarget {
                given: given.to_path_buf(),
                resolved: fs::canonicalize(given).map_err(|e| ReportError::io(given, e))?,
                mode: WriteMode::Replace,
            }),
            // A device, FIFO or socket; `/dev/stdout` onto a pipe has no canonical path
            // (its link names `pipe:[…]`), but opening the path as given works.
            Ok(_) => Ok(OutputTarget {
                given: given.to_path_buf(),
                resolved: fs::canonicalize(given).unwrap_or_else(|_| given.to_path_buf()),
                mode: WriteMode::InPlace,
            }),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Self::resolve_new(given),
            Err(e) => Err(ReportError::io(given, e)),
        }
    }

    /// [`OutputTarget::resolve`] of a path that names no existing file: a new file, or a
    /// (chain of) dangling symlink(s), whose final target is created.
    fn resolve_new(given: &Path) -> Result<OutputTarget, ReportError> {
        let mut at = given.to_path_buf();
        for _ in 0..MAX_LINKS {
            match fs::symlink_metadata(&at) {
                Ok(m) if m.file_type().is_symlink() => {
                    // Follow one link; a relative target is relative to the link's directory.
                    let target = fs::read_link(&at).map_err(|e| ReportError::io(given, e))?;
                    at = parent_dir(&at).join(target);
                }
                Ok(_) => {
                    // It appeared meanwhile: resolve it as an existing file.
                    return Self::resolve(&at).map(|t| OutputTarget {
                        given: given.to_path_buf(),
                        ..t
                    });
                }
                Err(e) if e.kind() == io::ErrorKind::NotFound => {
                    return Ok(OutputTarget {
                        given: given.to_path_buf(),
                        resolved: canonical_new(given, &at)?,
                        mode: WriteMode::Replace,
                    })
                }
                Err(e) => return Err(ReportError::io(given, e)),
            }
        }
        Err(ReportError::io(
            given,
            io::Error::other("too many levels of symbolic links"),
        ))
    }

    /// The directory the temporary file goes to: the resolved file's (for a symlink, its
    /// target's).
    pub fn temp_dir(&self) -> PathBuf {
        parent_dir(&self.resolved)
    }

    /// Checks that the output can be created: for a replaced file, by creating and removing a
    /// temporary file next to it. An in-place target is not opened (a FIFO would block until
    /// it has a reader).
    pub fn check_writable(&self) -> Result<(), ReportError> {
        match self.mode {
            WriteMode::Replace => temp_file(self)?
                .close()
                .map_err(|e| ReportError::io(&self.given, e)),
            WriteMode::InPlace => Ok(()),
        }
    }

    /// An anonymous spool file (already unlinked, so it can never be left behind) near the
    /// output: in its directory for a replaced file, in the system's temporary directory for an
    /// in-place target. For content produced while the run goes on (the CSV, the trace) and
    /// copied into the output when it is committed.
    pub fn spool(&self) -> Result<File, ReportError> {
        match self.mode {
            WriteMode::Replace => tempfile::tempfile_in(self.temp_dir()),
            WriteMode::InPlace => tempfile::tempfile(),
        }
        .map_err(|e| ReportError::io(&self.given, e))
    }
}

/// Whether `path` is, or goes through a symlink to, a file-descriptor link of
/// `/proc/<pid>/fd/` (`/dev/stdout` → `/proc/self/fd/1`).
fn names_a_descriptor(path: &Path) -> bool {
    let is_fd = |p: &Path| {
        p.starts_with("/proc")
            && p.parent()
                .and_then(Path::file_name)
                .is_some_and(|n| n == "fd")
    };
    let mut at = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        if is_fd(&at) || at.starts_with("/dev/fd") {
            return true;
        }
        match fs::read_link(&at) {
            Ok(t) => at = parent_dir(&at).join(t),
            Err(_) => return false,
        }
    }
    false
}

/// `(device, inode)` of an existing file, to catch hard links.
#[cfg(unix)]
fn file_id(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}
#[cfg(not(unix))]
fn file_id(_: &Path) -> Option<(u64, u64)> {
    None
}

fn same_file(a: &Path, b: &Path) -> bool {
    a == b || matches!((file_id(a), file_id(b)), (Some(x), Some(y)) if x == y)
}

/// Refuses outputs that would overwrite an input or each other. `inputs` are `(what, path)`
/// (`"the topology"`, `"the cycle"`, …) of files that exist; `outputs` are `(option, target)`
/// (`"--out"`, …). The first conflict is [`ReportError::OutputIsInput`] or
/// [`ReportError::OutputsAlias`], naming both files.
pub fn check_distinct(
    inputs: &[(&'static str, &Path)],
    outputs: &[(&'static str, &OutputTarget)],
) -> Result<(), ReportError> {
    let inputs: Vec<(&'static str, &Path, PathBuf)> = inputs
        .iter()
        .map(|&(what, p)| {
            (
                what,
                p,
                fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()),
            )
        })
        .collect();
    for (i, &(option, out)) in outputs.iter().enumerate() {
        if let Some((what, p, _)) = inputs.iter().find(|(_, _, c)| same_file(&out.resolved, c)) {
            return Err(ReportError::OutputIsInput(Box::new(super::Conflict {
                option,
                output: out.given.clone(),
                other: what,
                other_path: p.to_path_buf(),
                resolved: out.resolved.clone(),
            })));
        }
        // Any number of outputs may be discarded (`--out /dev/null --summary /dev/null`).
        let discarded = out.resolved == Path::new("/dev/null");
        if let Some(&(first, other)) = outputs[..i]
            .iter()
            .find(|(_, o)| !discarded && same_file(&out.resolved, &o.resolved))
        {
            return Err(ReportError::OutputsAlias(Box::new(super::Conflict {
                option,
                output: out.given.clone(),
                other: first,
                other_path: other.given.clone(),
                resolved: out.resolved.clone(),
            })));
        }
    }
    Ok(())
}

/// Creates the temporary file for `target` in [`OutputTarget::temp_dir`], named after the
/// destination (`.name.XXXXXX.tmp`), with the ordinary `0666 & !umask` permissions rather than
/// tempfile's private `0600`.
fn temp_file(target: &OutputTarget) -> Result<tempfile::NamedTempFile, ReportError> {
    let prefix = format!(
        ".{}.",
        target
            .resolved
            .file_name()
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
    b.tempfile_in(target.temp_dir())
        .map_err(|e| ReportError::io(&target.given, e))
}

/// One staged output.
enum Staged {
    /// A complete temporary file, renamed over `resolved` on commit (removed when dropped).
    Rename(OutputTarget, tempfile::TempPath),
    /// The complete content in an anonymous spool, copied into the in-place target on commit.
    Copy(OutputTarget, File),
}

/// A run's outputs, written all together or not at all (see the [module docs](self)).
#[derive(Default)]
pub struct OutputBatch {
    staged: Vec<Staged>,
}

impl std::fmt::Debug for OutputBatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OutputBatch")
            .field("staged", &self.staged.len())
            .finish()
    }
}

impl OutputBatch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Stages `target` with the content `write` produces: into a synced temporary file next
    /// to it (replace), or an anonymous spool (in place). Nothing is visible at the
    /// destination until [`OutputBatch::commit`]. Errors name the output; on error nothing of
    /// this output is left behind.
    pub fn stage<F>(&mut self, target: &OutputTarget, write: F) -> Result<(), ReportError>
    where
        F: FnOnce(&mut dyn Write) -> io::Result<()>,
    {
        let err = |e| ReportError::io(&target.given, e);
        match target.mode {
            WriteMode::Replace => {
                let mut tmp = temp_file(target)?;
                fill(tmp.as_file_mut(), write).map_err(err)?;
                tmp.as_file().sync_all().map_err(err)?;
                self.staged
                    .push(Staged::Rename(target.clone(), tmp.into_temp_path()));
            }
            WriteMode::InPlace => {
                let mut spool = target.spool()?;
                fill(&mut spool, write).map_err(err)?;
                spool.rewind().map_err(err)?;
                self.staged.push(Staged::Copy(target.clone(), spool));
            }
        }
        Ok(())
    }

    /// Writes every in-place target, then renames every temporary file over its destination.
    /// Staging already did all the work that can fail for a reason of the run; what is left
    /// can fail only for a reason of the file system (a device refusing data, a rename in
    /// one directory failing), and the error names the output concerned.
    pub fn commit(self) -> Result<(), ReportError> {
        let (copies, renames): (Vec<_>, Vec<_>) = self
            .staged
            .into_iter()
            .partition(|s| matches!(s, Staged::Copy(..)));
        for s in copies {
            if let Staged::Copy(target, mut spool) = s {
                let err = |e| ReportError::io(&target.given, e);
                // Appending: a no-op for a device or FIFO, and for a file behind a descriptor
                // (`>> log`) it keeps what the shell meant.
                let mut out = fs::OpenOptions::new()
                    .append(true)
                    .open(&target.resolved)
                    .map_err(err)?;
                io::copy(&mut spool, &mut out).map_err(err)?;
                out.flush().map_err(err)?;
            }
        }
        // Another run committing into the same directories waits: the pair of outputs
        // left behind by two concurrent runs is always one run's.
        let mut dirs: Vec<&OutputTarget> = renames
            .iter()
            .filter_map(|s| match s {
                Staged::Rename(t, _) => Some(t),
                Staged::Copy(..) => None,
            })
            .collect();
        dirs.sort_by_key(|t| t.temp_dir());
        dirs.dedup_by_key(|t| t.temp_dir());
        let _locks = dirs
            .into_iter()
            .map(lock_dir)
            .collect::<Result<Vec<_>, _>>()?;
        for s in renames {
            if let Staged::Rename(target, tmp) = s {
                tmp.persist(&target.resolved)
                    .map_err(|e| ReportError::io(&target.given, e.error))?;
            }
        }
        Ok(())
    }
}

/// An exclusive advisory lock (`flock`) on the directory `target`'s temporary file goes to,
/// held until the returned file is dropped. Where the file system does not support it, no
/// lock (`None`): the renames are then only as ordered as the runs happen to be.
fn lock_dir(target: &OutputTarget) -> Result<Option<File>, ReportError> {
    #[cfg(unix)]
    {
        use rustix::fs::{flock, FlockOperation};
        let dir = File::open(target.temp_dir()).map_err(|e| ReportError::io(&target.given, e))?;
        match flock(&dir, FlockOperation::LockExclusive) {
            Ok(()) => Ok(Some(dir)),
            Err(e) if e == rustix::io::Errno::NOSYS || e == rustix::io::Errno::NOTSUP => Ok(None),
            Err(e) => Err(ReportError::io(&target.given, e.into())),
        }
    }
    #[cfg(not(unix))]
    {
        let _ = target;
        Ok(None)
    }
}

/// Runs `write` on a buffered writer onto `file`, then flushes.
fn fill<F>(file: &mut File, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let mut w = BufWriter::with_capacity(1 << 16, file);
    write(&mut w)?;
    w.flush()
}

/// Copies a spool file (as written by the run) from its start into `w`.
pub fn copy_spool(spool: &mut File, w: &mut dyn Write) -> io::Result<()> {
    spool.rewind()?;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        match spool.read(&mut buf) {
            Ok(0) => return Ok(()),
            Ok(n) => w.write_all(&buf[..n])?,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// Checks that `path` can be an output file: it must resolve ([`OutputTarget::resolve`]:
/// not a directory, its directory must exist) and, unless it is written in place, a file must
/// be creatable next to it. Meant for the CLI to fail before it simulates rather than after.
pub fn check_writable(path: impl AsRef<Path>) -> Result<(), ReportError> {
    OutputTarget::resolve(path)?.check_writable()
}

/// Writes one file through an [`OutputBatch`]: `write` gets a buffered writer onto a
/// temporary file next to the file `path` resolves to (a symlink's target), which is synced
/// and renamed over it only if `write` returns `Ok`; a device or FIFO is written in place.
/// Otherwise (or if flushing, syncing or renaming fails) the temporary file is deleted and an
/// existing file keeps its old content. Errors name `path`.
pub fn write_atomic<F>(path: impl AsRef<Path>, write: F) -> Result<(), ReportError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let target = OutputTarget::resolve(path)?;
    let mut batch = OutputBatch::new();
    batch.stage(&target, write)?;
    batch.commit()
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

    #[test]
    fn targets_resolve_through_symlinks_and_devices_are_written_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let canon = fs::canonicalize(dir.path()).unwrap();
        let t = OutputTarget::resolve(dir.path().join("new.csv")).unwrap();
        assert_eq!(t.resolved, canon.join("new.csv"));
        assert_eq!(t.mode, WriteMode::Replace);
        #[cfg(unix)]
        {
            let sub = dir.path().join("sub");
            fs::create_dir(&sub).unwrap();
            std::os::unix::fs::symlink("sub/real.csv", dir.path().join("link.csv")).unwrap();
            let t = OutputTarget::resolve(dir.path().join("link.csv")).unwrap();
            assert_eq!(t.resolved, canon.join("sub").join("real.csv"));
            assert_eq!(t.temp_dir(), canon.join("sub"));
            write_string_atomic(dir.path().join("link.csv"), "x").unwrap();
            assert_eq!(fs::read_to_string(sub.join("real.csv")).unwrap(), "x");
            assert!(fs::symlink_metadata(dir.path().join("link.csv"))
                .unwrap()
                .file_type()
                .is_symlink());
            assert_eq!(entries(&sub), vec!["real.csv".to_string()]);
            if Path::new("/dev/null").exists() {
                let t = OutputTarget::resolve("/dev/null").unwrap();
                assert_eq!(t.mode, WriteMode::InPlace);
            }
        }
    }

    #[test]
    fn outputs_onto_inputs_or_each_other_are_refused_naming_both() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("t.ron");
        fs::write(&input, "keep").unwrap();
        let over = OutputTarget::resolve(dir.path().join(".").join("t.ron")).unwrap();
        let e = check_distinct(&[("the topology file", &input)], &[("--out", &over)]).unwrap_err();
        assert!(matches!(e, ReportError::OutputIsInput(_)), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("--out") && msg.contains("the topology file"),
            "{msg}"
        );
        let a = OutputTarget::resolve(dir.path().join("a")).unwrap();
        let b = OutputTarget::resolve(dir.path().join("b")).unwrap();
        check_distinct(
            &[("the topology file", &input)],
            &[("--out", &a), ("--plot", &b)],
        )
        .unwrap();
        let e =
            check_distinct(&[], &[("--out", &a), ("--plot", &b), ("--summary", &a)]).unwrap_err();
        assert!(
            e.to_string().contains("--out") && e.to_string().contains("--summary"),
            "{e}"
        );
        #[cfg(unix)]
        {
            let hard = dir.path().join("hard.ron");
            fs::hard_link(&input, &hard).unwrap();
            let t = OutputTarget::resolve(&hard).unwrap();
            assert!(check_distinct(&[("the topology file", &input)], &[("--out", &t)]).is_err());
        }
        assert_eq!(fs::read_to_string(&input).unwrap(), "keep");
    }

    #[test]
    fn a_batch_whose_later_output_fails_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let first = OutputTarget::resolve(dir.path().join("first.csv")).unwrap();
        let second = OutputTarget::resolve(dir.path().join("second.json")).unwrap();
        let mut batch = OutputBatch::new();
        batch.stage(&first, |w| w.write_all(b"complete")).unwrap();
        assert!(!first.resolved.exists(), "visible before the commit");
        let e = batch
            .stage(&second, |_| Err(io::Error::other("boom")))
            .unwrap_err();
        assert!(e.to_string().contains("second.json"), "{e}");
        drop(batch);
        assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));

        let mut batch = OutputBatch::new();
        batch.stage(&first, |w| w.write_all(b"1")).unwrap();
        batch.stage(&second, |w| w.write_all(b"2")).unwrap();
        batch.commit().unwrap();
        assert_eq!(
            entries(dir.path()),
            vec!["first.csv".to_string(), "second.json".to_string()]
        );
        assert_eq!(fs::read_to_string(&second.resolved).unwrap(), "2");
    }
}
