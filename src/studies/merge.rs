//! Merging the tables of a sharded sweep (`evdevs sweep merge PARTS… --out FILE`): every point
//! exactly once, and the same file an unsharded run writes.
//!
//! Each part is sorted by point (a sweep writes it so); the parts are merged point by point,
//! streaming, so memory does not grow with the table. A point missing between two present
//! ones, a point in two parts, parts with different columns or a point with other cycles than
//! the first are errors naming the points and the parts; nothing is written then. Without the
//! study, a missing run of points at the very end cannot be seen: give `--study` (the
//! [`Sweep`]) to check the count and the parameter values too.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::report::{self, OutputTarget, WriteMode};

use super::output::{csv_err, io, Format};
use super::parquet;
use super::sweep::Sweep;
use super::StudyError;

/// What a merge wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MergeOutcome {
    /// Points.
    pub points: u64,
    /// Rows.
    pub rows: u64,
}

/// Most missing or duplicated points listed in an error.
const MAX_LISTED: usize = 20;

/// One part being read.
struct Part {
    path: PathBuf,
    rd: csv::Reader<BufReader<File>>,
    /// The next record, read ahead.
    next: Option<csv::StringRecord>,
    line: u64,
}

impl Part {
    fn open(path: &Path) -> Result<(Part, csv::StringRecord), StudyError> {
        let mut f = File::open(path).map_err(|e| io(path, e))?;
        let f = if is_parquet(&mut f).map_err(|e| io(path, e))? {
            let mut csv = tempfile::tempfile().map_err(|e| io(path, e))?;
            parquet::parquet_to_csv(f, &mut csv)?;
            csv.seek(SeekFrom::Start(0)).map_err(|e| io(path, e))?;
            csv
        } else {
            f
        };
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(BufReader::new(f));
        let mut header = csv::StringRecord::new();
        if !rd.read_record(&mut header).map_err(|e| csv_err(path, e))? {
            return Err(StudyError::Table {
                path: path.to_path_buf(),
                message: "empty: not a sweep table".into(),
            });
        }
        if header.get(0) != Some("point") || header.get(1) != Some("cycle") {
            return Err(StudyError::Table {
                path: path.to_path_buf(),
                message: "not a sweep table: its header does not start with point,cycle".into(),
            });
        }
        let mut part = Part {
            path: path.to_path_buf(),
            rd,
            next: None,
            line: 1,
        };
        part.advance()?;
        Ok((part, header))
    }

    /// Reads the next record into `next`.
    fn advance(&mut self) -> Result<(), StudyError> {
        let mut rec = csv::StringRecord::new();
        self.next = if self
            .rd
            .read_record(&mut rec)
            .map_err(|e| csv_err(&self.path, e))?
        {
            self.line += 1;
            Some(rec)
        } else {
            None
        };
        Ok(())
    }

    /// The point of the next record.
    fn point(&self) -> Result<Option<u64>, StudyError> {
        match &self.next {
            None => Ok(None),
            Some(r) => r
                .get(0)
                .and_then(|p| p.parse().ok())
                .map(Some)
                .ok_or_else(|| StudyError::Table {
                    path: self.path.clone(),
                    message: format!("line {}: the point is not an integer", self.line),
                }),
        }
    }
}

fn is_parquet(f: &mut File) -> std::io::Result<bool> {
    let mut magic = [0u8; 4];
    let n = f.read(&mut magic)?;
    f.seek(SeekFrom::Start(0))?;
    Ok(n == 4 && &magic == b"PAR1")
}

/// Problems found while merging (reported together).
#[derive(Default)]
struct Problems {
    missing: Vec<(u64, u64)>,
    duplicated: Vec<String>,
    other: Vec<String>,
}

impl Problems {
    fn missing_range(&mut self, from: u64, to: u64) {
        self.missing.push((from, to));
    }

    fn is_empty(&self) -> bool {
        self.missing.is_empty() && self.duplicated.is_empty() && self.other.is_empty()
    }

    fn message(&self) -> String {
        let mut parts = Vec::new();
        if !self.missing.is_empty() {
            let count: u64 = self.missing.iter().map(|(a, b)| b - a + 1).sum();
            let listed: Vec<String> = self
                .missing
                .iter()
                .take(MAX_LISTED)
                .map(|&(a, b)| {
                    if a == b {
                        a.to_string()
                    } else {
                        format!("{a}-{b}")
                    }
                })
                .collect();
            let more = if self.missing.len() > MAX_LISTED {
                ", …"
            } else {
                ""
            };
            parts.push(format!(
                "{count} point{} missing: {}{more}",
                if count == 1 { "" } else { "s" },
                listed.join(", ")
            ));
        }
        if !self.duplicated.is_empty() {
            let more = if self.duplicated.len() > MAX_LISTED {
                "; …"
            } else {
                ""
            };
            let listed: Vec<&str> = self
                .duplicated
                .iter()
                .take(MAX_LISTED)
                .map(String::as_str)
                .collect();
            parts.push(format!("duplicated: {}{more}", listed.join("; ")));
        }
        parts.extend(self.other.iter().take(MAX_LISTED).cloned());
        parts.join("; ")
    }
}

/// Merges the sweep tables `parts` (CSV or Parquet, told apart by their content) into `out`,
/// written as `format` once every check passed. With `study`, the points must be exactly the
/// study's and their parameter values the study's.
pub fn merge(
    parts: &[PathBuf],
    out: &Path,
    format: Format,
    study: Option<&Sweep>,
) -> Result<MergeOutcome, StudyError> {
    if parts.is_empty() {
        return Err(StudyError::Merge("no parts given".into()));
    }
    let target = OutputTarget::resolve(out)?;
    let study_inputs = study.map(Sweep::inputs).unwrap_or_default();
    let inputs: Vec<(&'static str, &Path)> = parts
        .iter()
        .map(|p| ("a part", p.as_path()))
        .chain(
            study_inputs
                .iter()
                .map(|p| ("an input of the study", p.as_path())),
        )
        .collect();
    report::check_distinct(&inputs, &[("--out", &target)])?;
    let mut readers = Vec::with_capacity(parts.len());
    let mut header: Option<csv::StringRecord> = None;
    for p in parts {
        let (part, h) = Part::open(p)?;
        match &header {
            None => header = Some(h),
            Some(first) if *first != h => {
                return Err(StudyError::Merge(format!(
                    "{} and {} have different columns (not parts of one study)",
                    parts[0].display(),
                    p.display()
                )))
            }
            Some(_) => {}
        }
        readers.push(part);
    }
    let header = header.unwrap_or_default();
    if let Some(s) = study {
        let expected = s.header();
        if header.iter().ne(expected.iter().map(String::as_str)) {
            return Err(StudyError::Merge(format!(
                "the parts' columns are not those of {}",
                s.study.path.display()
            )));
        }
    }
    let staging = tempfile::tempfile().map_err(|e| io(out, e))?;
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(std::io::BufWriter::new(staging));
    w.write_record(&header).map_err(|e| csv_err(out, e))?;
    let outcome = merge_rows(&mut readers, &mut w, &header, study)?;
    let mut staged = w
        .into_inner()
        .map_err(|e| io(out, e.into_error()))?
        .into_inner()
        .map_err(|e| io(out, e.into_error()))?;
    staged.seek(SeekFrom::Start(0)).map_err(|e| io(out, e))?;
    write_out(staged, &target, format, study, &header)?;
    Ok(outcome)
}

/// The k-way merge of the parts by point, checking as it goes.
fn merge_rows(
    parts: &mut [Part],
    w: &mut csv::Writer<std::io::BufWriter<File>>,
    header: &csv::StringRecord,
    study: Option<&Sweep>,
) -> Result<MergeOutcome, StudyError> {
    let mut heap = BinaryHeap::new();
    for (i, p) in parts.iter().enumerate() {
        if let Some(pt) = p.point()? {
            heap.push(Reverse((pt, i)));
        }
    }
    let mut problems = Problems::default();
    let mut cycles: Option<Vec<String>> = None;
    let (mut expected, mut rows) = (0u64, 0u64);
    let mut last: Option<(u64, usize)> = None;
    let n_params = study.map_or(0, |s| s.parameters.len());
    while let Some(Reverse((pt, i))) = heap.pop() {
        if let Some((lp, li)) = last {
            if pt == lp {
                problems.duplicated.push(format!(
                    "point {pt} is in {} and in {}",
                    parts[li].path.display(),
                    parts[i].path.display()
                ));
            }
        }
        if pt > expected {
            problems.missing_range(expected, pt - 1);
        }
        // This point's rows: consecutive in part i.
        let mut these = Vec::new();
        while parts[i].point()? == Some(pt) {
            let rec = parts[i].next.take().unwrap_or_default();
            if rec.len() != header.len() {
                problems.other.push(format!(
                    "{} line {}: {} cells, the header has {}",
                    parts[i].path.display(),
                    parts[i].line,
                    rec.len(),
                    header.len()
                ));
            }
            these.push(rec);
            parts[i].advance()?;
        }
        let names: Vec<String> = these
            .iter()
            .map(|r| r.get(1).unwrap_or("").to_string())
            .collect();
        match &cycles {
            None => cycles = Some(names),
            Some(c) if *c != names => problems.other.push(format!(
                "point {pt} in {} has the cycles {names:?}, the first point {c:?}",
                parts[i].path.display()
            )),
            Some(_) => {}
        }
        if let Some(s) = study {
            check_against_study(s, pt, &these, n_params, &parts[i].path, &mut problems);
        }
        if last.map_or(true, |(lp, _)| pt != lp) {
            for r in &these {
                w.write_record(r).map_err(|e| csv_err(&parts[i].path, e))?;
                rows += 1;
            }
        }
        match parts[i].point()? {
            Some(next) if next <= pt => problems.other.push(format!(
                "{} line {}: point {next} after point {pt} (a part is sorted by point)",
                parts[i].path.display(),
                parts[i].line
            )),
            Some(next) => heap.push(Reverse((next, i))),
            None => {}
        }
        expected = expected.max(pt + 1);
        last = Some((pt, i));
    }
    if let Some(s) = study {
        let n = s.study.len();
        if expected < n {
            problems.missing_range(expected, n - 1);
        }
    }
    if !problems.is_empty() {
        let mut m = problems.message();
        if study.is_none() && !problems.missing.is_empty() {
            m.push_str(&format!(
                " (and any after point {}: give --study STUDY.ron to check the end too)",
                expected.saturating_sub(1)
            ));
        }
        return Err(StudyError::Merge(m));
    }
    Ok(MergeOutcome {
        points: expected,
        rows,
    })
}

/// Point `pt` exists in the study and its rows carry the study's parameter values.
fn check_against_study(
    s: &Sweep,
    pt: u64,
    rows: &[csv::StringRecord],
    n_params: usize,
    part: &Path,
    problems: &mut Problems,
) {
    if pt >= s.study.len() {
        problems.other.push(format!(
            "point {pt} in {} is not in the study ({} points)",
            part.display(),
            s.study.len()
        ));
        return;
    }
    let cells = s.param_cells(pt);
    let names = s.cycle_names();
    let ok = rows.len() == names.len()
        && rows.iter().zip(names).all(|(r, c)| {
            r.get(1) == Some(c.as_str())
                && (0..n_params).all(|j| r.get(2 + j) == Some(cells[j].as_str()))
        });
    if !ok {
        problems.other.push(format!(
            "point {pt} in {} does not hold the study's cycles and values ({})",
            part.display(),
            cells.join(", ")
        ));
    }
}

/// Writes the staged CSV to the target, atomically.
fn write_out(
    mut staged: File,
    target: &OutputTarget,
    format: Format,
    study: Option<&Sweep>,
    header: &csv::StringRecord,
) -> Result<(), StudyError> {
    match format {
        Format::Csv => {
            report::write_atomic(&target.given, |w| std::io::copy(&mut staged, w).map(|_| ()))?;
        }
        Format::Parquet => {
            let schema = match study {
                Some(s) => super::output::schema(s),
                None => inferred_schema(header, &mut staged).map_err(|e| io(&target.given, e))?,
            };
            let tmp = match target.mode {
                WriteMode::Replace => tempfile::NamedTempFile::new_in(target.temp_dir()),
                WriteMode::InPlace => tempfile::NamedTempFile::new(),
            }
            .map_err(|e| io(&target.given, e))?;
            let f = tmp.reopen().map_err(|e| io(&target.given, e))?;
            parquet::csv_to_parquet(&mut staged, &schema, f)?;
            let mut f = tmp.reopen().map_err(|e| io(&target.given, e))?;
            report::write_atomic(&target.given, |w| std::io::copy(&mut f, w).map(|_| ()))?;
        }
    }
    Ok(())
}

/// A schema from the table alone: `point` an integer, `cycle` and `status` text, a
/// parameter column a number when every cell of it reads as one (what a sweep writes for a
/// numeric parameter), the metrics after `status` numbers.
fn inferred_schema(
    header: &csv::StringRecord,
    staged: &mut File,
) -> Result<parquet::TableSchema, std::io::Error> {
    use parquet::ColumnKind;
    let status = header
        .iter()
        .position(|h| h == "status")
        .unwrap_or(header.len());
    let mut numeric = vec![true; status];
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(BufReader::new(&*staged));
    for rec in rd.records() {
        let rec = rec.map_err(std::io::Error::other)?;
        for (j, flag) in numeric.iter_mut().enumerate().skip(2) {
            *flag &= rec.get(j).is_some_and(|c| c.parse::<f64>().is_ok());
        }
    }
    staged.seek(SeekFrom::Start(0))?;
    let columns = header
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let kind = match i {
                0 => ColumnKind::UInt,
                i if i < status && i >= 2 && numeric[i] => ColumnKind::Float,
                i if i <= status => ColumnKind::Text,
                _ => ColumnKind::Float,
            };
            (h.to_string(), kind)
        })
        .collect();
    Ok(parquet::TableSchema { columns })
}
