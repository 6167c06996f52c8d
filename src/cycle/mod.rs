//! Drive cycles: a target speed (and optionally a road grade) against time, piecewise linear
//! between the points.
//!
//! # CSV format
//!
//! ```text
//! time_s,speed_mps[,grade]
//! 0.0,0.0
//! 1.0,0.45
//! ```
//!
//! * The header is required and must be exactly `time_s,speed_mps` or `time_s,speed_mps,grade`
//!   (grade = rise/run, positive uphill; 0 when the column is absent). Cells may be padded
//!   with spaces, blank lines are skipped, lines starting with `#` are comments, CRLF is fine.
//! * The first time must be exactly 0 s: a cycle is a trace from the start of the run, so
//!   [`DriveCycle::duration_s`] is the last time and the Driver needs no offset. Times must
//!   strictly increase; speeds must be in [0, [`MAX_SPEED_MPS`]]; every value finite; `|grade| ≤` [`MAX_GRADE`]
//!   (which catches a percentage written where a fraction belongs); at least 2 points.
//!
//! Each violation is a [`CycleError`] naming the file and the 1-based line.
//!
//! # Bundled cycles and name resolution
//!
//! [`BUNDLED_CYCLES`] (`udds`, `hwfet`) ship in `models/cycles/` and are also embedded in the
//! binary ([`DriveCycle::bundled`]). [`DriveCycle::resolve`] takes a CLI `--cycle` argument:
//! anything containing `/` or `\` or ending in `.csv` is a path; otherwise it is a name,
//! matched case-insensitively, first against `<models_dir>/cycles/*.csv` (when a models
//! directory is given and holds such a file — so edited or extra cycles there win), then
//! against the embedded copies. An unknown name lists what is available, with a did-you-mean.
//!
//! ```
//! use evdevs::cycle::DriveCycle;
//!
//! let udds = DriveCycle::bundled("UDDS")?;
//! assert_eq!(udds.duration_s(), 1369.0);
//! assert!((udds.distance_m() - 11_990.4).abs() < 1.0);
//!
//! let c = DriveCycle::from_points("ramp", &[(0.0, 0.0), (10.0, 5.0), (20.0, 5.0)])?;
//! assert_eq!(c.speed_at(5.0), 2.5);
//! assert_eq!(c.speed_at(99.0), 5.0); // clamped
//! assert_eq!(c.breakpoints().collect::<Vec<_>>(), [10.0]);
//! # Ok::<(), evdevs::cycle::CycleError>(())
//! ```

mod error;

pub use error::CycleError;

use crate::table::{interp_clamped, interp_clamped_hinted};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest accepted |grade| [-] (rise/run; 1.0 = 45°).
pub const MAX_GRADE: f64 = 1.0;

/// Largest accepted cycle speed [m/s] (540 km/h): beyond it a road-load demand (∝ v³) is no
/// longer a vehicle's, and at 1e300 m/s it overflows to ∞ and NaN.
pub const MAX_SPEED_MPS: f64 = 150.0;

/// Two adjacent segment slopes closer than this are "the same" for
/// [`DriveCycle::breakpoints`] [m/s² for speed, 1/s for grade]: CSV decimals make exact
/// comparison of constant-acceleration ramps unreliable.
pub const BREAKPOINT_SLOPE_TOL: f64 = 1e-9;

/// Names of the cycles embedded in the binary (and shipped in `models/cycles/`).
pub const BUNDLED_CYCLES: &[&str] = &["udds", "hwfet"];

fn embedded(name: &str) -> Option<&'static str> {
    match name {
        "udds" => Some(include_str!("../../models/cycles/udds.csv")),
        "hwfet" => Some(include_str!("../../models/cycles/hwfet.csv")),
        _ => None,
    }
}

/// A validated drive cycle: `time_s[0] = 0`, strictly increasing times, speeds ≥ 0, finite
/// values, `|grade| ≤` [`MAX_GRADE`], at least 2 points. Between points, speed and grade are
/// linear in time; outside `[0, duration]` they are clamped to the end values.
///
/// The points are shared: a clone (the model's, the Driver's, the Road's) costs no copy of
/// them, so a long cycle is held once however many blocks follow it.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveCycle {
    name: String,
    time_s: Arc<[f64]>,
    speed_mps: Arc<[f64]>,
    grade: Arc<[f64]>,
}

/// The points of a cycle being read.
struct Points {
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
    grade: Vec<f64>,
}

/// Accumulates and validates points in order.
struct Builder<'a> {
    file: &'a str,
    name: String,
    cycle: Points,
}

impl<'a> Builder<'a> {
    fn new(name: &str, file: &'a str) -> Self {
        let cycle = Points {
            time_s: Vec::new(),
            speed_mps: Vec::new(),
            grade: Vec::new(),
        };
        Builder {
            file,
            name: name.to_string(),
            cycle,
        }
    }

    fn push(&mut self, line: usize, t: f64, v: f64, g: f64) -> Result<(), CycleError> {
        use CycleError::*;
        let file = || self.file.to_string();
        for (column, value) in [("time_s", t), ("speed_mps", v), ("grade", g)] {
            if !value.is_finite() {
                return Err(NotFinite {
                    file: file(),
                    line,
                    column,
                    value,
                });
            }
        }
        match self.cycle.time_s.last() {
            None if t != 0.0 => {
                return Err(StartNotZero {
                    file: file(),
                    line,
                    time: t,
                })
            }
            Some(&previous) if t <= previous => {
                return Err(TimeNotIncreasing {
                    file: file(),
                    line,
                    time: t,
                    previous,
                });
            }
            _ => {}
        }
        if v < 0.0 {
            return Err(NegativeSpeed {
                file: file(),
                line,
                value: v,
            });
        }
        if v > MAX_SPEED_MPS {
            return Err(SpeedTooHigh {
                file: file(),
                line,
                value: v,
                max: MAX_SPEED_MPS,
            });
        }
        if g.abs() > MAX_GRADE {
            return Err(GradeTooLarge {
                file: file(),
                line,
                value: g,
                max: MAX_GRADE,
            });
        }
        self.cycle.time_s.push(t);
        self.cycle.speed_mps.push(v);
        self.cycle.grade.push(g);
        Ok(())
    }

    fn finish(self) -> Result<DriveCycle, CycleError> {
        let count = self.cycle.time_s.len();
        if count < 2 {
            return Err(CycleError::TooFewPoints {
                file: self.file.into(),
                count,
            });
        }
        let Points {
            time_s,
            speed_mps,
            grade,
        } = self.cycle;
        Ok(DriveCycle {
            name: self.name,
            time_s: time_s.into(),
            speed_mps: speed_mps.into(),
            grade: grade.into(),
        })
    }
}

/// Maps csv positions to 1-based line numbers. csv-core reports a record's byte offset as
/// the end of the previous record, before the terminator, blank and comment lines it skipped
/// (and its own line counter is off by one per CRLF), so skip those and count `\n` here.
struct Lines<'a> {
    bytes: &'a [u8],
    at: usize,
    line: usize,
}

impl Lines<'_> {
    fn line_of(&mut self, pos: Option<&csv::Position>) -> usize {
        let b = self.bytes;
        let mut s = pos.map_or(self.at, |p| p.byte() as usize).min(b.len());
        loop {
            while s < b.len() && (b[s] == b'\r' || b[s] == b'\n') {
                s += 1;
            }
            if s < b.len() && b[s] == b'#' {
                while s < b.len() && b[s] != b'\n' {
                    s += 1;
                }
            } else {
                break;
            }
        }
        if s < self.at {
            (self.at, self.line) = (0, 1);
        }
        self.line += b[self.at..s].iter().filter(|&&c| c == b'\n').count();
        self.at = s;
        self.line
    }
}

/// Parses CSV bytes; `file` labels errors.
fn parse_csv(name: &str, file: &str, bytes: &[u8]) -> Result<DriveCycle, CycleError> {
    let mut lines = Lines {
        bytes,
        at: 0,
        line: 1,
    };
    let csv_error = |lines: &mut Lines, e: csv::Error| CycleError::Csv {
        file: file.into(),
        line: lines.line_of(e.position()),
        message: e.to_string(),
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(bytes);
    let header = rdr.headers().map_err(|e| csv_error(&mut lines, e))?.clone();
    let columns: Vec<&str> = header.iter().collect();
    let with_grade = match columns.as_slice() {
        ["time_s", "speed_mps"] => false,
        ["time_s", "speed_mps", "grade"] => true,
        _ => {
            return Err(CycleError::Header {
                file: file.into(),
                line: lines.line_of(header.position()),
                found: columns.join(","),
            })
        }
    };
    let mut b = Builder::new(name, file);
    for record in rdr.records() {
        let record = record.map_err(|e| csv_error(&mut lines, e))?;
        let line = lines.line_of(record.position());
        if record.len() != columns.len() {
            return Err(CycleError::ColumnCount {
                file: file.into(),
                line,
                expected: columns.len(),
                found: record.len(),
            });
        }
        let cell = |i: usize, column: &'static str| {
            record[i]
                .parse::<f64>()
                .map_err(|_| CycleError::NotNumeric {
                    file: file.into(),
                    line,
                    column,
                    value: record[i].to_string(),
                })
        };
        let t = cell(0, "time_s")?;
        let v = cell(1, "speed_mps")?;
        let g = if with_grade { cell(2, "grade")? } else { 0.0 };
        b.push(line, t, v, g)?;
    }
    b.finish()
}

/// A `--cycle` argument that names a file rather than a cycle.
/// Whether a `--cycle` argument is a path (it holds a `/` or `\\`, or ends in `.csv`) rather
/// than a name.
pub fn is_path_like(s: &str) -> bool {
    s.contains(['/', '\\']) || s.to_ascii_lowercase().ends_with(".csv")
}

/// `*.csv` files in `<models_dir>/cycles`, as (lowercase stem, path), sorted.
fn models_cycles(models_dir: Option<&Path>) -> Vec<(String, PathBuf)> {
    let Some(dir) = models_dir else {
        return Vec::new();
    };
    let Ok(entries) = std::fs::read_dir(dir.join("cycles")) else {
        return Vec::new();
    };
    let mut found: Vec<(String, PathBuf)> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case("csv")))
        .filter_map(|p| Some((p.file_stem()?.to_str()?.to_ascii_lowercase(), p)))
        .collect();
    found.sort();
    found
}

/// The directory whose `cycles/*.csv` a topology's cycle names are looked up in
/// ([`DriveCycle::resolve`]): the topology file's directory.
pub fn models_dir(topology: &Path) -> PathBuf {
    topology
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

impl DriveCycle {
    /// Loads a cycle from a CSV file (see the [module docs](self) for the format); the name is
    /// the file stem.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, CycleError> {
        let path = path.as_ref();
        Self::from_file_bytes(path, &Self::read_file(path)?)
    }

    /// The bytes of the cycle file `path`, read as [`from_path`](Self::from_path) reads them
    /// (a regular file of at most [`MAX_INPUT_BYTES`](crate::text::MAX_INPUT_BYTES): a FIFO
    /// or a device is refused, not read).
    pub fn read_file(path: &Path) -> Result<Vec<u8>, CycleError> {
        crate::text::read_input(path).map_err(|error| CycleError::Io {
            file: path.display().to_string(),
            error,
        })
    }

    /// The cycle of the CSV file `path` whose bytes ([`read_file`](Self::read_file)) are
    /// `bytes`; the name is the file stem, errors name the path.
    pub fn from_file_bytes(path: &Path, bytes: &[u8]) -> Result<Self, CycleError> {
        let file = path.display().to_string();
        if let Err((offset, line, column)) = crate::text::utf8(bytes) {
            return Err(CycleError::InvalidUtf8 {
                file,
                line,
                column,
                offset,
            });
        }
        let name = path
            .file_stem()
            .map_or(file.clone(), |s| s.to_string_lossy().into_owned());
        parse_csv(&name, &file, bytes)
    }

    /// Parses CSV text; `name` names the cycle and labels errors.
    pub fn from_csv_str(name: &str, csv: &str) -> Result<Self, CycleError> {
        parse_csv(name, name, csv.as_bytes())
    }

    /// A cycle from `(time \[s\], speed [m/s])` points on a flat road, validated like a file
    /// (errors give the 1-based point index as the line).
    pub fn from_points(name: &str, points: &[(f64, f64)]) -> Result<Self, CycleError> {
        let mut b = Builder::new(name, name);
        for (i, &(t, v)) in points.iter().enumerate() {
            b.push(i + 1, t, v, 0.0)?;
        }
        b.finish()
    }

    /// A cycle from columns: times \[s\], speeds \[m/s\] and, optionally, grades (rise/run
    /// \[-\]; a flat road without them), validated like a file (errors give the 1-based point
    /// index as the line). Columns of different lengths are [`CycleError::Lengths`].
    pub fn from_arrays(
        name: &str,
        time_s: &[f64],
        speed_mps: &[f64],
        grade: Option<&[f64]>,
    ) -> Result<Self, CycleError> {
        let n = time_s.len();
        if speed_mps.len() != n || grade.is_some_and(|g| g.len() != n) {
            return Err(CycleError::Lengths {
                file: name.to_string(),
                time_s: n,
                speed_mps: speed_mps.len(),
                grade: grade.map(<[f64]>::len),
            });
        }
        let mut b = Builder::new(name, name);
        for i in 0..n {
            let g = grade.map_or(0.0, |g| g[i]);
            b.push(i + 1, time_s[i], speed_mps[i], g)?;
        }
        b.finish()
    }

    /// The embedded copy of a bundled cycle ([`BUNDLED_CYCLES`]), by case-insensitive name.
    pub fn bundled(name: &str) -> Result<Self, CycleError> {
        let lower = name.to_ascii_lowercase();
        match embedded(&lower) {
            Some(text) => parse_csv(&lower, &format!("<bundled {lower}>"), text.as_bytes()),
            None => Err(Self::unknown(name, &[])),
        }
    }

    /// Resolves a `--cycle NAME|PATH` argument (see the [module docs](self)): a path is loaded;
    /// a name is looked up case-insensitively in `<models_dir>/cycles/*.csv`, then among the
    /// embedded [`BUNDLED_CYCLES`].
    pub fn resolve(name_or_path: &str, models_dir: Option<&Path>) -> Result<Self, CycleError> {
        if is_path_like(name_or_path) {
            return Self::from_path(name_or_path);
        }
        let lower = name_or_path.to_ascii_lowercase();
        let on_disk = models_cycles(models_dir);
        if let Some((_, path)) = on_disk.iter().find(|(stem, _)| *stem == lower) {
            return Self::from_path(path);
        }
        if embedded(&lower).is_some() {
            return Self::bundled(&lower);
        }
        Err(Self::unknown(name_or_path, &on_disk))
    }

    /// The file [`DriveCycle::resolve`] reads for `name_or_path`: `None` for an embedded
    /// bundled cycle (or a name that resolves to nothing).
    pub fn resolve_path(name_or_path: &str, models_dir: Option<&Path>) -> Option<PathBuf> {
        if is_path_like(name_or_path) {
            return Some(PathBuf::from(name_or_path));
        }
        let lower = name_or_path.to_ascii_lowercase();
        models_cycles(models_dir)
            .into_iter()
            .find(|(stem, _)| *stem == lower)
            .map(|(_, path)| path)
    }

    fn unknown(name: &str, on_disk: &[(String, PathBuf)]) -> CycleError {
        let mut available: Vec<String> = BUNDLED_CYCLES.iter().map(|s| s.to_string()).collect();
        available.extend(on_disk.iter().map(|(s, _)| s.clone()));
        available.sort();
        available.dedup();
        let lower = name.to_ascii_lowercase();
        let suggestion = crate::devs::did_you_mean(&lower, available.iter().map(String::as_str));
        CycleError::UnknownCycle {
            name: name.to_string(),
            suggestion,
            available,
        }
    }

    /// The cycle's name (file stem, bundled name, or the name given).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Point times \[s\], starting at 0, strictly increasing.
    pub fn time_s(&self) -> &[f64] {
        &self.time_s
    }

    /// Target speeds at the points [m/s], ≥ 0.
    pub fn speed_mps(&self) -> &[f64] {
        &self.speed_mps
    }

    /// Road grade at the points [-] (rise/run; 0 when the file had no grade column).
    pub fn grade(&self) -> &[f64] {
        &self.grade
    }

    /// Number of points (≥ 2).
    pub fn num_points(&self) -> usize {
        self.time_s.len()
    }

    /// Duration \[s\] = the last time.
    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1]
    }

    /// Distance \[m\] of the trace, integrating the piecewise-linear speed exactly (trapezoid).
    pub fn distance_m(&self) -> f64 {
        let (t, v) = (&self.time_s, &self.speed_mps);
        (1..t.len())
            .map(|i| 0.5 * (v[i - 1] + v[i]) * (t[i] - t[i - 1]))
            .sum()
    }

    /// Target speed [m/s] at time `t` \[s\]: linear between points, clamped outside.
    pub fn speed_at(&self, t: f64) -> f64 {
        interp_clamped(&self.time_s, &self.speed_mps, t)
    }

    /// [`speed_at`](Self::speed_at) with a segment cursor `hint` (start at 0, keep it between
    /// calls): O(1) when successive times move forward by about a segment or less. The same
    /// value, bit for bit, whatever the hint.
    pub fn speed_at_hinted(&self, t: f64, hint: &mut usize) -> f64 {
        interp_clamped_hinted(&self.time_s, &self.speed_mps, t, hint)
    }

    /// Grade [-] at time `t` \[s\]: linear between points, clamped outside.
    pub fn grade_at(&self, t: f64) -> f64 {
        interp_clamped(&self.time_s, &self.grade, t)
    }

    /// Interior point times \[s\] (strictly between 0 and the duration), in order, where the
    /// target speed changes slope by more than [`BREAKPOINT_SLOPE_TOL`]: between 0, these
    /// times and the duration, the target speed is linear, so a Driver can schedule its events
    /// there.
    pub fn breakpoints(&self) -> impl Iterator<Item = f64> + '_ {
        slope_changes(&self.time_s, &self.speed_mps)
    }

    /// Like [`DriveCycle::breakpoints`], for the grade (for the Road block).
    pub fn grade_breakpoints(&self) -> impl Iterator<Item = f64> + '_ {
        slope_changes(&self.time_s, &self.grade)
    }
}

fn slope_changes<'a>(t: &'a [f64], y: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
    let slope = move |i: usize| (y[i + 1] - y[i]) / (t[i + 1] - t[i]);
    (1..t.len() - 1)
        .filter(move |&i| (slope(i) - slope(i - 1)).abs() > BREAKPOINT_SLOPE_TOL)
        .map(move |i| t[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The brief's acceptance band on distance vs FASTSim.
    const DISTANCE_REL_TOL: f64 = 1e-3;
    /// Both we and FASTSim integrate the same trapezoids: agreement to rounding.
    const SAME_SUM_TOL: f64 = 1e-12;
    /// Linear interpolation on hand-picked values.
    const EXACT: f64 = 1e-14;
    /// FASTSim 3.1.0's UDDS distance [km] (`fastsim_reference.json`).
    const FASTSIM_UDDS_KM: f64 = 11.990433188724952;
    /// FASTSim 3.1.0's HWFET distance [km].
    const FASTSIM_HWFET_KM: f64 = 16.506817470511123;

    fn models_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
    }

    fn parse(text: &str) -> Result<DriveCycle, CycleError> {
        DriveCycle::from_csv_str("t.csv", text)
    }

    /// A fresh directory under the system temp dir.
    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("evdevs-cycle-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn bundled_udds() {
        let c = DriveCycle::bundled("udds").unwrap();
        assert_eq!(c.name(), "udds");
        assert_eq!(c.num_points(), 1370);
        assert_eq!(c.duration_s(), 1369.0);
        assert!(c.grade().iter().all(|&g| g == 0.0));
        let km = c.distance_m() / 1000.0;
        assert_relative_eq!(km, FASTSIM_UDDS_KM, max_relative = DISTANCE_REL_TOL);
        assert_relative_eq!(km, FASTSIM_UDDS_KM, max_relative = SAME_SUM_TOL);
    }

    #[test]
    fn bundled_hwfet() {
        let c = DriveCycle::bundled("HwFeT").unwrap();
        assert_eq!(c.name(), "hwfet");
        assert_eq!(c.num_points(), 766);
        assert_eq!(c.duration_s(), 765.0);
        let km = c.distance_m() / 1000.0;
        assert_relative_eq!(km, FASTSIM_HWFET_KM, max_relative = DISTANCE_REL_TOL);
        assert_relative_eq!(km, FASTSIM_HWFET_KM, max_relative = SAME_SUM_TOL);
    }

    #[test]
    fn embedded_and_file_copies_agree() {
        for name in BUNDLED_CYCLES {
            let file = DriveCycle::from_path(models_dir().join(format!("cycles/{name}.csv")));
            assert_eq!(file.unwrap(), DriveCycle::bundled(name).unwrap());
        }
    }

    #[test]
    fn resolve_names_and_paths() {
        let udds = DriveCycle::bundled("udds").unwrap();
        assert_eq!(DriveCycle::resolve("UDDS", None).unwrap(), udds);
        assert_eq!(
            DriveCycle::resolve("udds", Some(&models_dir())).unwrap(),
            udds
        );
        let missing = Path::new("/nonexistent-models-dir");
        assert_eq!(DriveCycle::resolve("udds", Some(missing)).unwrap(), udds);
        let path = models_dir().join("cycles/hwfet.csv");
        let c = DriveCycle::resolve(path.to_str().unwrap(), None).unwrap();
        assert_eq!(c, DriveCycle::bundled("hwfet").unwrap());
        // A name ending in .csv is a path (relative to the working directory).
        assert!(matches!(
            DriveCycle::resolve("udds.csv", None),
            Err(CycleError::Io { .. })
        ));

        // A models dir can override a bundled cycle and add new ones.
        let dir = temp_dir("resolve");
        std::fs::create_dir_all(dir.join("cycles")).unwrap();
        std::fs::write(dir.join("cycles/udds.csv"), "time_s,speed_mps\n0,0\n2,1\n").unwrap();
        std::fs::write(dir.join("cycles/US06.csv"), "time_s,speed_mps\n0,0\n5,3\n").unwrap();
        assert_eq!(
            DriveCycle::resolve("udds", Some(&dir))
                .unwrap()
                .duration_s(),
            2.0
        );
        let us06 = DriveCycle::resolve("us06", Some(&dir)).unwrap();
        assert_eq!((us06.name(), us06.duration_s()), ("US06", 5.0));
        let err = DriveCycle::resolve("us6", Some(&dir)).unwrap_err();
        match &err {
            CycleError::UnknownCycle { available, .. } => {
                assert_eq!(available, &["hwfet", "udds", "us06"])
            }
            e => panic!("{e}"),
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unknown_name_suggests() {
        let err = DriveCycle::resolve("udss", None).unwrap_err();
        match &err {
            CycleError::UnknownCycle {
                name,
                suggestion,
                available,
            } => {
                assert_eq!(name, "udss");
                assert_eq!(suggestion.as_deref(), Some("udds"));
                assert_eq!(available, &["hwfet", "udds"]);
            }
            e => panic!("{e}"),
        }
        let msg = err.to_string();
        assert!(
            msg.contains("did you mean \"udds\"") && msg.contains("hwfet, udds"),
            "{msg}"
        );
        let err = DriveCycle::bundled("zzzzzz").unwrap_err();
        assert!(
            matches!(
                err,
                CycleError::UnknownCycle {
                    suggestion: None,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn missing_file() {
        let err = DriveCycle::from_path("/nonexistent/dir/cycle.csv").unwrap_err();
        assert!(
            matches!(&err, CycleError::Io { file, .. } if file == "/nonexistent/dir/cycle.csv")
        );
        assert!(
            err.to_string()
                .starts_with("/nonexistent/dir/cycle.csv: cannot read"),
            "{err}"
        );
    }

    #[test]
    fn file_errors_name_the_path_and_line() {
        let dir = temp_dir("bad");
        let p = dir.join("bad.csv");
        std::fs::write(&p, "time_s,speed_mps\r\n0,0\r\n1,-2\r\n").unwrap();
        let err = DriveCycle::from_path(&p).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("{}:3: speed_mps -2 is negative", p.display())
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// (CSV, expected line, predicate on the error) for each malformed case.
    #[test]
    fn malformed_csv_cases() {
        use CycleError::*;
        type Check = fn(&CycleError) -> bool;
        let cases: &[(&str, &str, usize, Check)] = &[
            ("empty file", "", 1, |e| matches!(e, Header { .. })),
            (
                "wrong names",
                "time,speed\n0,0\n1,1\n",
                1,
                |e| matches!(e, Header { found, .. } if found == "time,speed"),
            ),
            (
                "extra header column",
                "time_s,speed_mps,slope\n0,0,0\n",
                1,
                |e| matches!(e, Header { .. }),
            ),
            ("too many cells", "time_s,speed_mps\n0,0\n1,1,0\n", 3, |e| {
                matches!(
                    e,
                    ColumnCount {
                        expected: 2,
                        found: 3,
                        ..
                    }
                )
            }),
            (
                "too few cells",
                "time_s,speed_mps,grade\n0,0,0\n1,1\n",
                3,
                |e| {
                    matches!(
                        e,
                        ColumnCount {
                            expected: 3,
                            found: 2,
                            ..
                        }
                    )
                },
            ),
            (
                "non-numeric",
                "time_s,speed_mps\n0,0\n1,abc\n",
                3,
                |e| matches!(e, NotNumeric { column: "speed_mps", value, .. } if value == "abc"),
            ),
            ("empty cell", "time_s,speed_mps\n0,0\n,1\n", 3, |e| {
                matches!(
                    e,
                    NotNumeric {
                        column: "time_s",
                        ..
                    }
                )
            }),
            ("NaN", "time_s,speed_mps\n0,0\n1,NaN\n", 3, |e| {
                matches!(
                    e,
                    NotFinite {
                        column: "speed_mps",
                        ..
                    }
                )
            }),
            (
                "inf grade",
                "time_s,speed_mps,grade\n0,0,0\n1,1,inf\n",
                3,
                |e| {
                    matches!(
                        e,
                        NotFinite {
                            column: "grade",
                            ..
                        }
                    )
                },
            ),
            (
                "negative speed",
                "time_s,speed_mps\n0,0\n1,1\n2,-0.5\n",
                4,
                |e| matches!(e, NegativeSpeed { value, .. } if *value == -0.5),
            ),
            (
                "time repeats",
                "time_s,speed_mps\n0,0\n1,1\n1,2\n",
                4,
                |e| matches!(e, TimeNotIncreasing { time, previous, .. } if *time == 1.0 && *previous == 1.0),
            ),
            (
                "time decreases",
                "time_s,speed_mps\n0,0\n2,1\n1,2\n",
                4,
                |e| matches!(e, TimeNotIncreasing { .. }),
            ),
            (
                "start not zero",
                "time_s,speed_mps\n1,0\n2,0\n",
                2,
                |e| matches!(e, StartNotZero { time, .. } if *time == 1.0),
            ),
            (
                "grade in percent",
                "time_s,speed_mps,grade\n0,0,0\n1,1,5\n",
                3,
                |e| matches!(e, GradeTooLarge { value, .. } if *value == 5.0),
            ),
            (
                "comments shift lines",
                "# a comment\ntime_s,speed_mps\n# another\n0,0\n1,x\n",
                5,
                |e| matches!(e, NotNumeric { .. }),
            ),
            (
                "unbalanced quote",
                "time_s,speed_mps\n0,0\n\"1,1\n",
                3,
                |e| matches!(e, ColumnCount { found: 1, .. }),
            ),
            (
                "CRLF, blank and comment lines",
                "time_s,speed_mps\r\n\r\n# c\r\n0,0\r\n\r\n1,-1\r\n",
                6,
                |e| matches!(e, NegativeSpeed { .. }),
            ),
            ("comment before header", "# c\n\ntime,speed_mps\n", 3, |e| {
                matches!(e, Header { .. })
            }),
        ];
        for (what, text, line, check) in cases {
            let err = parse(text).unwrap_err();
            assert!(check(&err), "{what}: unexpected error {err:?}");
            assert!(
                err.to_string().starts_with(&format!("t.csv:{line}: ")),
                "{what}: expected line {line}, got: {err}"
            );
        }
        for (what, text, count) in [
            ("header only", "time_s,speed_mps\n", 0),
            ("one point", "time_s,speed_mps\n0,0\n", 1),
        ] {
            let err = parse(text).unwrap_err();
            assert!(
                matches!(err, TooFewPoints { count: c, .. } if c == count),
                "{what}: {err}"
            );
        }
    }

    #[test]
    fn from_points_validates_with_point_index() {
        let err = DriveCycle::from_points("p", &[(0.0, 0.0), (1.0, 1.0), (0.5, 1.0)]).unwrap_err();
        assert!(
            matches!(err, CycleError::TimeNotIncreasing { line: 3, .. }),
            "{err}"
        );
        let err = DriveCycle::from_points("p", &[(0.0, 0.0)]).unwrap_err();
        assert!(
            matches!(err, CycleError::TooFewPoints { count: 1, .. }),
            "{err}"
        );
    }

    #[test]
    fn from_arrays_matches_a_file_and_checks_lengths() {
        let c = DriveCycle::from_arrays(
            "a",
            &[0.0, 10.0, 20.0],
            &[0.0, 5.0, 5.0],
            Some(&[0.0, 0.02, -0.02]),
        )
        .unwrap();
        let f = parse("time_s,speed_mps,grade\n0,0,0\n10,5,0.02\n20,5,-0.02\n").unwrap();
        assert_eq!(
            (c.time_s(), c.speed_mps(), c.grade()),
            (f.time_s(), f.speed_mps(), f.grade())
        );
        let flat = DriveCycle::from_arrays("a", &[0.0, 1.0], &[0.0, 1.0], None).unwrap();
        assert_eq!(flat.grade(), &[0.0, 0.0]);
        let err = DriveCycle::from_arrays("a", &[0.0, 1.0], &[0.0], None).unwrap_err();
        assert!(
            matches!(
                err,
                CycleError::Lengths {
                    time_s: 2,
                    speed_mps: 1,
                    grade: None,
                    ..
                }
            ),
            "{err}"
        );
        let err = DriveCycle::from_arrays("a", &[0.0, 1.0], &[0.0, 1.0], Some(&[0.0])).unwrap_err();
        assert!(err.to_string().contains("grade 1"), "{err}");
        let err = DriveCycle::from_arrays("a", &[0.0, 1.0], &[0.0, f64::NAN], None).unwrap_err();
        assert!(
            matches!(err, CycleError::NotFinite { line: 2, .. }),
            "{err}"
        );
    }

    #[test]
    fn accepts_padding_crlf_blank_lines_and_grade() {
        let c =
            parse("time_s, speed_mps ,grade\r\n 0 , 0, 0.0\r\n\r\n10, 5, 0.02\r\n20,5,-0.02\r\n")
                .unwrap();
        assert_eq!(c.num_points(), 3);
        assert_eq!(c.grade(), &[0.0, 0.02, -0.02]);
        assert_relative_eq!(c.grade_at(5.0), 0.01, max_relative = EXACT);
        assert_relative_eq!(c.grade_at(15.0), 0.0, epsilon = EXACT);
        assert_eq!(c.grade_at(-1.0), 0.0);
        assert_eq!(c.grade_at(1e6), -0.02);
        assert_relative_eq!(c.distance_m(), 25.0 + 50.0, max_relative = EXACT);
        assert_eq!(c.grade_breakpoints().collect::<Vec<_>>(), [10.0]);
        assert_eq!(c.breakpoints().collect::<Vec<_>>(), [10.0]);
    }

    #[test]
    fn interpolation_and_breakpoints() {
        let pts = [
            (0.0, 0.0),
            (1.0, 1.0),
            (2.0, 2.0),
            (4.0, 2.0),
            (5.0, 0.0),
            (7.0, 0.0),
        ];
        let c = DriveCycle::from_points("p", &pts).unwrap();
        assert_eq!(c.duration_s(), 7.0);
        assert_relative_eq!(c.distance_m(), 0.5 + 1.5 + 4.0 + 1.0, max_relative = EXACT);
        for (t, v) in [
            (0.0, 0.0),
            (0.5, 0.5),
            (1.5, 1.5),
            (3.0, 2.0),
            (4.25, 1.5),
            (6.0, 0.0),
        ] {
            assert_relative_eq!(c.speed_at(t), v, epsilon = EXACT);
        }
        assert_eq!(c.speed_at(-3.0), 0.0);
        assert_eq!(c.speed_at(100.0), 0.0);
        assert!(c.speed_at(f64::NAN).is_nan());
        assert_eq!(c.breakpoints().collect::<Vec<_>>(), [2.0, 4.0, 5.0]);
        assert_eq!(c.grade_breakpoints().count(), 0);
        let two = DriveCycle::from_points("two", &[(0.0, 1.0), (3.0, 2.0)]).unwrap();
        assert_eq!(two.breakpoints().count(), 0);
    }

    /// Between consecutive breakpoints (with 0 and the duration) the UDDS target speed is
    /// linear, so scheduling only at breakpoints loses nothing.
    #[test]
    fn udds_is_linear_between_breakpoints() {
        const LINEAR_TOL_MPS: f64 = 1e-6;
        let c = DriveCycle::bundled("udds").unwrap();
        let mut knots = vec![0.0];
        knots.extend(c.breakpoints());
        knots.push(c.duration_s());
        assert!(
            knots.len() > 100 && knots.len() < c.num_points(),
            "{}",
            knots.len()
        );
        assert!(knots.windows(2).all(|w| w[0] < w[1]));
        for w in knots.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let (v0, v1) = (c.speed_at(t0), c.speed_at(t1));
            for (&t, &v) in c.time_s().iter().zip(c.speed_mps()) {
                if t > t0 && t < t1 {
                    let lin = v0 + (v1 - v0) * (t - t0) / (t1 - t0);
                    assert!((v - lin).abs() < LINEAR_TOL_MPS, "t = {t}: {v} vs {lin}");
                }
            }
        }
    }
}
