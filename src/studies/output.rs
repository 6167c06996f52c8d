//! Writing a sweep's table: rows streamed into `<out>.partial` as the points finish, in order;
//! the file appears under its own name only when complete (renamed, or converted to Parquet).
//! `--resume` reads the partial file back, keeps its complete points (checked against the
//! study) and continues after them.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::report::{self, OutputTarget, WriteMode};

use super::parquet::{self, ColumnKind, TableSchema};
use super::sweep::{Progress, Shard, Sweep};
use super::table::{self, Row};
use super::StudyError;

/// The table's file format.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated values with a header row.
    #[default]
    Csv,
    /// Apache Parquet, typed columns.
    Parquet,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Format, String> {
        match s.to_ascii_lowercase().as_str() {
            "csv" => Ok(Format::Csv),
            "parquet" => Ok(Format::Parquet),
            _ => Err(format!("unknown format {s:?}: csv or parquet")),
        }
    }
}

/// How to run a sweep into a file.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Worker threads (≥ 1).
    pub jobs: usize,
    /// The points this process runs.
    pub shard: Shard,
    /// Continue from `<out>.partial` left by an interrupted run.
    pub resume: bool,
    /// The output format.
    pub format: Format,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            shard: Shard::ALL,
            resume: false,
            format: Format::Csv,
        }
    }
}

/// What a finished sweep did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SweepOutcome {
    /// Points of the shard.
    pub points: u64,
    /// Points found done in the partial file (`--resume`).
    pub resumed: u64,
    /// Rows of the table.
    pub rows: u64,
    /// Rows whose status is not `ok`.
    pub not_ok: u64,
}

/// The Parquet schema of a sweep's table: `point` an integer, numeric parameters and metrics
/// floats, the rest text.
pub fn schema(sweep: &Sweep) -> TableSchema {
    let mut columns = vec![
        ("point".to_string(), ColumnKind::UInt),
        ("cycle".to_string(), ColumnKind::Text),
    ];
    for p in &sweep.study.parameters {
        let kind = if p.numeric() {
            ColumnKind::Float
        } else {
            ColumnKind::Text
        };
        columns.push((p.path.clone(), kind));
    }
    columns.push(("status".to_string(), ColumnKind::Text));
    columns.extend(sweep.metrics.iter().map(|m| (m.clone(), ColumnKind::Float)));
    TableSchema { columns }
}

/// `<path>.partial`, beside `path`.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Runs `sweep` (the points of `opts.shard`) into `out`. The rows go to `<out>.partial` as the
/// points finish; on success the partial file becomes `out` (renamed, or converted to Parquet
/// and removed). When `cancel` stops it, the partial file stays for `--resume` and the error
/// is [`StudyError::Interrupted`].
pub fn sweep_to_file(
    sweep: &Sweep,
    out: &Path,
    opts: &SweepOptions,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<SweepOutcome, StudyError> {
    let target = OutputTarget::resolve(out)?;
    let inputs = sweep.inputs();
    let named: Vec<(&'static str, &Path)> =
        inputs.iter().map(|p| ("an input", p.as_path())).collect();
    report::check_distinct(&named, &[("--out", &target)])?;
    let total = opts.shard.len(sweep.study.len());
    if let Some(done) = already_complete(sweep, &target, opts, total)? {
        progress(Progress { done: total, total });
        return Ok(done);
    }
    let (mut file, partial, resumed) = open_partial(sweep, &target, opts)?;
    let header = sweep.header();
    let mut stats = Stats::default();
    if resumed.points == 0 {
        file.set_len(0).map_err(|e| io(&partial, e))?;
        file.seek(SeekFrom::Start(0)).map_err(|e| io(&partial, e))?;
        let mut w = csv::Writer::from_writer(&mut file);
        w.write_record(&header).map_err(|e| csv_err(&partial, e))?;
        w.flush().map_err(|e| io(&partial, e))?;
    } else {
        stats.rows = resumed.rows;
        stats.not_ok = resumed.not_ok;
        file.set_len(resumed.bytes).map_err(|e| io(&partial, e))?;
    }
    file.seek(SeekFrom::End(0)).map_err(|e| io(&partial, e))?;
    progress(Progress {
        done: resumed.points,
        total,
    });
    let done = {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(BufWriter::with_capacity(1 << 16, &mut file));
        let mut write = |rows: &[Row]| -> Result<(), StudyError> {
            for r in rows {
                table::write_row(&mut w, r).map_err(|e| csv_err(&partial, e))?;
                stats.rows += 1;
                stats.not_ok += u64::from(r.status != "ok");
            }
            w.flush().map_err(|e| io(&partial, e))
        };
        sweep.run_points(
            opts.shard,
            resumed.points,
            opts.jobs,
            &mut write,
            progress,
            cancel,
        )?
    };
    if done < total {
        return Err(StudyError::Interrupted {
            done,
            total,
            partial: partial.clone(),
        });
    }
    finish(sweep, file, &partial, &target, opts.format)?;
    Ok(SweepOutcome {
        points: total,
        resumed: resumed.points,
        rows: stats.rows,
        not_ok: stats.not_ok,
    })
}

#[derive(Default)]
struct Stats {
    rows: u64,
    not_ok: u64,
}

/// What `--resume` found in the partial file.
#[derive(Clone, Copy, Debug, Default)]
struct Resumed {
    /// Complete points.
    points: u64,
    /// Their rows.
    rows: u64,
    /// Rows not `ok` among them.
    not_ok: u64,
    /// Bytes of the file up to the end of the last complete point.
    bytes: u64,
}

/// With `--resume` and no partial file: a CSV output that already holds every point of this
/// study's shard is done (a requeued cluster task that had finished).
fn already_complete(
    sweep: &Sweep,
    target: &OutputTarget,
    opts: &SweepOptions,
    total: u64,
) -> Result<Option<SweepOutcome>, StudyError> {
    if !opts.resume
        || opts.format != Format::Csv
        || target.mode != WriteMode::Replace
        || partial_path(&target.resolved).exists()
    {
        return Ok(None);
    }
    let Ok(mut f) = File::open(&target.resolved) else {
        return Ok(None);
    };
    match scan_partial(sweep, &mut f, &target.given, opts.shard) {
        Ok(r) if r.points == total => Ok(Some(SweepOutcome {
            points: total,
            resumed: total,
            rows: r.rows,
            not_ok: r.not_ok,
        })),
        _ => Ok(None),
    }
}

/// Opens (or creates) the partial file, locked; with `--resume`, reads what it holds.
fn open_partial(
    sweep: &Sweep,
    target: &OutputTarget,
    opts: &SweepOptions,
) -> Result<(File, PathBuf, Resumed), StudyError> {
    if target.mode == WriteMode::InPlace {
        if opts.resume {
            return Err(StudyError::Table {
                path: target.given.clone(),
                message: "--resume needs --out to be a file (a device or descriptor cannot be \
                          resumed)"
                    .into(),
            });
        }
        let f = tempfile::tempfile().map_err(|e| io(&target.given, e))?;
        return Ok((f, target.given.clone(), Resumed::default()));
    }
    let partial = partial_path(&target.resolved);
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&partial)
        .map_err(|e| io(&partial, e))?;
    lock(&file, &partial)?;
    let len = file.metadata().map_err(|e| io(&partial, e))?.len();
    if len > 0 && !opts.resume {
        return Err(StudyError::Table {
            path: partial,
            message: "an interrupted sweep left this file: add --resume to continue it, or \
                      delete it to start again"
                .into(),
        });
    }
    let resumed = if len > 0 {
        scan_partial(sweep, &mut file, &partial, opts.shard)?
    } else {
        Resumed::default()
    };
    Ok((file, partial, resumed))
}

/// An exclusive advisory lock on the partial file, so two sweeps never write one file.
fn lock(file: &File, path: &Path) -> Result<(), StudyError> {
    #[cfg(unix)]
    {
        use rustix::fs::{flock, FlockOperation};
        match flock(file, FlockOperation::NonBlockingLockExclusive) {
            Ok(()) => Ok(()),
            Err(e) if e == rustix::io::Errno::NOSYS || e == rustix::io::Errno::NOTSUP => Ok(()),
            Err(e) if e == rustix::io::Errno::WOULDBLOCK => Err(StudyError::Table {
                path: path.to_path_buf(),
                message: "another sweep is writing this file".into(),
            }),
            Err(e) => Err(io(path, e.into())),
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        Ok(())
    }
}

/// Reads the partial file: its header must be this sweep's, its rows this shard's points in
/// order with their parameter values; an incomplete last point (a kill mid-write) is dropped.
fn scan_partial(
    sweep: &Sweep,
    file: &mut File,
    path: &Path,
    shard: Shard,
) -> Result<Resumed, StudyError> {
    // A kill may have cut the last record anywhere, inside a quoted cell too: a record that
    // ends the file is whole only if the file ends with a newline and it has every cell.
    let len = file.seek(SeekFrom::End(0)).map_err(|e| io(path, e))?;
    let ends_clean = len == 0 || {
        let mut last = [0u8; 1];
        file.seek(SeekFrom::End(-1)).map_err(|e| io(path, e))?;
        file.read_exact(&mut last).map_err(|e| io(path, e))?;
        last[0] == b'\n'
    };
    file.seek(SeekFrom::Start(0)).map_err(|e| io(path, e))?;
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(std::io::BufReader::new(&*file));
    let bad = |message: String| StudyError::Table {
        path: path.to_path_buf(),
        message: format!(
            "{message}; it is not from this study: delete it, or write to another --out"
        ),
    };
    let header = sweep.header();
    let mut rec = csv::StringRecord::new();
    let whole = |rd: &csv::Reader<_>, rec: &csv::StringRecord| {
        rd.position().byte() < len || (ends_clean && rec.len() == header.len())
    };
    if !rd.read_record(&mut rec).map_err(|e| csv_err(path, e))? || !whole(&rd, &rec) {
        return Ok(Resumed::default());
    }
    if rec.iter().ne(header.iter().map(String::as_str)) {
        return Err(bad("its header differs from this study's columns".into()));
    }
    let n = sweep.study.len();
    let cycles = sweep.cycle_names();
    let mut r = Resumed {
        bytes: rd.position().byte(),
        ..Resumed::default()
    };
    let (mut rows_in_point, mut not_ok_in_point) = (0u64, 0u64);
    let mut expected = sweep.param_cells(shard.point(0, n).unwrap_or(0));
    while rd.read_record(&mut rec).map_err(|e| csv_err(path, e))? {
        if !whole(&rd, &rec) {
            break;
        }
        let line = rd.position().line().saturating_sub(1);
        let Some(p) = shard.point(r.points, n) else {
            return Err(bad(format!(
                "line {line}: more rows than the study has points"
            )));
        };
        let c = rows_in_point as usize;
        let ok = rec.len() == header.len()
            && rec.get(0) == Some(p.to_string().as_str())
            && rec.get(1) == Some(cycles[c].as_str())
            && (0..expected.len()).all(|j| rec.get(2 + j) == Some(expected[j].as_str()));
        if !ok {
            return Err(bad(format!(
                "line {line}: expected point {p} on cycle \"{}\" with {}",
                cycles[c],
                expected.join(", ")
            )));
        }
        rows_in_point += 1;
        not_ok_in_point += u64::from(rec.get(2 + expected.len()) != Some("ok"));
        if rows_in_point as usize == cycles.len() {
            r.points += 1;
            r.rows += rows_in_point;
            r.not_ok += not_ok_in_point;
            r.bytes = rd.position().byte();
            rows_in_point = 0;
            not_ok_in_point = 0;
            if let Some(next) = shard.point(r.points, n) {
                expected = sweep.param_cells(next);
            }
        }
    }
    Ok(r)
}

/// The complete partial file becomes the output.
fn finish(
    sweep: &Sweep,
    mut file: File,
    partial: &Path,
    target: &OutputTarget,
    format: Format,
) -> Result<(), StudyError> {
    file.seek(SeekFrom::Start(0)).map_err(|e| io(partial, e))?;
    match (format, target.mode) {
        (Format::Csv, WriteMode::Replace) => {
            file.sync_all().map_err(|e| io(partial, e))?;
            std::fs::rename(partial, &target.resolved).map_err(|e| io(&target.given, e))?;
        }
        (Format::Csv, WriteMode::InPlace) => {
            report::write_atomic(&target.given, |w| std::io::copy(&mut file, w).map(|_| ()))?;
        }
        (Format::Parquet, mode) => {
            let dir = target.temp_dir();
            let tmp = match mode {
                WriteMode::Replace => tempfile::NamedTempFile::new_in(&dir),
                WriteMode::InPlace => tempfile::NamedTempFile::new(),
            }
            .map_err(|e| io(&target.given, e))?;
            let out = tmp.reopen().map_err(|e| io(&target.given, e))?;
            parquet::csv_to_parquet(&mut file, &schema(sweep), out)?;
            match mode {
                WriteMode::Replace => {
                    tmp.as_file().sync_all().map_err(|e| io(&target.given, e))?;
                    tmp.persist(&target.resolved)
                        .map_err(|e| io(&target.given, e.error))?;
                    std::fs::remove_file(partial).map_err(|e| io(partial, e))?;
                }
                WriteMode::InPlace => {
                    let mut f = tmp.reopen().map_err(|e| io(&target.given, e))?;
                    report::write_atomic(&target.given, |w| std::io::copy(&mut f, w).map(|_| ()))?;
                }
            }
        }
    }
    Ok(())
}

pub(super) fn io(path: &Path, error: std::io::Error) -> StudyError {
    StudyError::Io {
        path: path.to_path_buf(),
        error,
    }
}

pub(super) fn csv_err(path: &Path, e: csv::Error) -> StudyError {
    StudyError::Table {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}
