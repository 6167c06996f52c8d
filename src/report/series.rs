//! The recorded time series: named `f64` columns, stored row-major.
//!
//! By convention the first column is `time_s` and every column name carries its SI unit
//! (`speed_mps`, `soc`, `battery_power_w`, …). The CSV form is a header line followed by one
//! line per row; numbers use Rust's `Display` for `f64`, the shortest text that parses back to
//! the identical value, so the output is deterministic and round-trips exactly
//! ([`Series::from_csv`]).
//!
//! A run hands its rows to a [`SeriesSink`] as it produces them: a [`Series`] keeps them in
//! memory, a [`CsvSink`] streams them into a spool file (memory flat in the length of the
//! run), a [`NullSink`] drops them.

use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Seek, Write};
use std::path::Path;

use super::{write_atomic, ReportError};

/// The unit of a series column by the naming convention of the probe columns (the leaf after
/// the last `.`): a unit suffix (`_s` s, `_mps` m/s, `_m` m, `_w` W, `_j` J, `_v` V, `_a` A,
/// `_c` °C, `_kg` kg, `_l` L, …), `soc` and `grade` dimensionless (`"1"`: a fraction, rise
/// over run), the on/off flags `"0/1"`, the controller's `mode` a `"code"`. `None` for a name
/// the convention does not cover.
pub fn column_unit(name: &str) -> Option<&'static str> {
    let leaf = name.rsplit('.').next().unwrap_or(name);
    match leaf {
        "soc" | "grade" => return Some("1"),
        "stopped" | "on" | "empty" | "engine_on" => return Some("0/1"),
        "mode" => return Some("code"),
        _ => {}
    }
    // Longest suffixes first: `_mps2` before `_mps` before `_s`.
    const SUFFIXES: [(&str, &str); 20] = [
        ("_rad_s", "rad/s"),
        ("_mps2", "m/s²"),
        ("_kwh", "kWh"),
        ("_mps", "m/s"),
        ("_kmh", "km/h"),
        ("_rpm", "rpm"),
        ("_pct", "%"),
        ("_km", "km"),
        ("_kw", "kW"),
        ("_kg", "kg"),
        ("_nm", "N·m"),
        ("_s", "s"),
        ("_m", "m"),
        ("_w", "W"),
        ("_j", "J"),
        ("_v", "V"),
        ("_a", "A"),
        ("_c", "°C"),
        ("_k", "K"),
        ("_l", "L"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| leaf.len() > suffix.len() && leaf.ends_with(suffix))
        .map(|&(_, unit)| unit)
}

/// A table of samples: `columns.len()` values per row, rows stored one after another.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Column names; by convention `columns[0] == "time_s"`.
    pub columns: Vec<String>,
    /// Values, row-major: row `i` is `rows[i * width .. (i + 1) * width]`.
    pub rows: Vec<f64>,
}

impl Series {
    /// An empty series with these columns (the first one should be `time_s`). Column names are
    /// expected to be unique; lookups by name find the first match.
    pub fn new<S: Into<String>>(columns: impl IntoIterator<Item = S>) -> Self {
        Series {
            columns: columns.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        match self.width() {
            0 => 0,
            w => self.rows.len() / w,
        }
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Apply `f` to every value of column `col` (a unit conversion once the run is over).
    pub fn map_column(&mut self, col: usize, f: impl Fn(f64) -> f64) {
        let w = self.columns.len();
        if col >= w {
            return;
        }
        for r in self.rows.chunks_mut(w) {
            r[col] = f(r[col]);
        }
    }
    /// Appends a row; it must have exactly one value per column.
    pub fn push_row(&mut self, row: &[f64]) -> Result<(), ReportError> {
        if row.len() != self.width() || row.is_empty() {
            return Err(ReportError::RowLength {
                expected: self.width(),
                got: row.len(),
            });
        }
        self.rows.extend_from_slice(row);
        Ok(())
    }

    /// Row `i`, if it exists.
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        let w = self.width();
        (i < self.len()).then(|| &self.rows[i * w..(i + 1) * w])
    }

    /// The last row, if any.
    pub fn last_row(&self) -> Option<&[f64]> {
        self.len().checked_sub(1).and_then(|i| self.row(i))
    }

    /// All rows, in order.
    pub fn iter_rows(&self) -> impl Iterator<Item = &[f64]> + '_ {
        self.rows.chunks_exact(self.width().max(1))
    }

    /// Index of the column called `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The values of column `index`, without copying.
    pub fn column_iter(&self, index: usize) -> impl Iterator<Item = f64> + '_ {
        let w = self.width();
        let n = if index < w { self.len() } else { 0 };
        (0..n).map(move |r| self.rows[r * w + index])
    }

    /// A copy of the column called `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        self.column_index(name)
            .map(|i| self.column_iter(i).collect())
    }

    /// The first column (time, by convention).
    pub fn time(&self) -> Vec<f64> {
        self.column_iter(0).collect()
    }

    /// Writes the CSV: header, then one line per row, `\n`-terminated. Column names that need
    /// it are quoted (RFC 4180); numbers never need quoting.
    pub fn to_csv<W: Write>(&self, mut w: W) -> io::Result<()> {
        w.write_all(&csv_header(&self.columns)?)?;
        let mut line = String::with_capacity(16 * self.width());
        for row in self.iter_rows() {
            csv_line(&mut line, row);
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }

    /// Writes the CSV to `path` atomically ([`write_atomic`]).
    pub fn write_csv_file(&self, path: impl AsRef<Path>) -> Result<(), ReportError> {
        write_atomic(path, |w| self.to_csv(w))
    }

    /// Reads a CSV written by [`Series::to_csv`] (or any numeric CSV with a header line).
    pub fn from_csv<R: Read>(r: R) -> Result<Self, ReportError> {
        let mut rd = csv::ReaderBuilder::new().has_headers(true).from_reader(r);
        let columns: Vec<String> = rd
            .headers()
            .map_err(|e| ReportError::Csv(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut s = Series::new(columns);
        let mut row = Vec::with_capacity(s.width());
        for (n, rec) in rd.records().enumerate() {
            let rec = rec.map_err(|e| ReportError::Csv(e.to_string()))?;
            row.clear();
            for field in rec.iter() {
                let v: f64 = field.trim().parse().map_err(|_| {
                    ReportError::Csv(format!("line {}: {field:?} is not a number", n + 2))
                })?;
                row.push(v);
            }
            s.push_row(&row)?;
        }
        Ok(s)
    }
}

/// The CSV header line of `columns` (RFC 4180 quoting where needed), `\n`-terminated.
fn csv_header(columns: &[String]) -> io::Result<Vec<u8>> {
    let mut buf = Vec::new();
    {
        let mut header = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(&mut buf);
        header.write_record(columns).map_err(io::Error::from)?;
        header.flush()?;
    }
    Ok(buf)
}

/// `row` as one CSV line into `line` (cleared first), `\n`-terminated.
fn csv_line(line: &mut String, row: &[f64]) {
    use std::fmt::Write as _;
    line.clear();
    for (k, v) in row.iter().enumerate() {
        if k > 0 {
            line.push(',');
        }
        let _ = write!(line, "{v}");
    }
    line.push('\n');
}

/// A column whose unit is known only once the run is over: every value becomes
/// `value / divisor` (the fuel column, kg → L with the run's fuel density \[kg/L\]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rescale {
    /// The column's index.
    pub column: usize,
    /// What every value is divided by.
    pub divisor: f64,
}

/// Where a run's time series goes, row by row, as the run produces it.
///
/// A run calls [`begin`](SeriesSink::begin) once, [`push_row`](SeriesSink::push_row) once
/// per sample, and, if it succeeds, [`finish`](SeriesSink::finish) once. An error from the
/// sink stops the run (and is its error): a sink can also cancel a run, by returning
/// [`ReportError::Interrupted`].
///
/// `begin` starts a new series: the sink discards every column and row it was given before,
/// finished or not. Several runs can so go to one sink and leave only the last one's series
/// (a charge-sustaining run repeats the cycle into the same sink,
/// [`run_charge_sustaining`](crate::run::run_charge_sustaining)).
pub trait SeriesSink {
    /// Starts a new series with these column names, before its first row: everything the
    /// sink holds from an earlier series is dropped.
    fn begin(&mut self, columns: &[String]) -> Result<(), ReportError>;
    /// One row: one value per column, in column order.
    fn push_row(&mut self, row: &[f64]) -> Result<(), ReportError>;
    /// The run is over; `rescale` is applied to every row already pushed.
    fn finish(&mut self, rescale: Option<Rescale>) -> Result<(), ReportError>;
    /// About `rows` rows will follow the last [`begin`](SeriesSink::begin) (a hint, from the
    /// run's end and sample period): a sink that keeps the rows may reserve room for them.
    /// Default: nothing.
    fn expect_rows(&mut self, _rows: usize) {}
}

/// The in-memory sink: the series a [`run`](crate::run::run) returns.
impl SeriesSink for Series {
    fn begin(&mut self, columns: &[String]) -> Result<(), ReportError> {
        self.columns = columns.to_vec();
        self.rows.clear();
        Ok(())
    }
    fn push_row(&mut self, row: &[f64]) -> Result<(), ReportError> {
        Series::push_row(self, row)
    }
    fn finish(&mut self, rescale: Option<Rescale>) -> Result<(), ReportError> {
        if let Some(r) = rescale {
            self.map_column(r.column, |v| v / r.divisor);
        }
        Ok(())
    }
    /// Reserves the rows at once (no regrowth and copy while the run goes on).
    fn expect_rows(&mut self, rows: usize) {
        // At most 65,536 rows ahead (longer runs grow as before): a hint never reserves gigabytes.
        self.rows
            .reserve(rows.min(1 << 16).saturating_mul(self.width()));
    }
}

/// A sink that keeps nothing (a run for its summary only).
#[derive(Clone, Copy, Debug, Default)]
pub struct NullSink;

impl SeriesSink for NullSink {
    fn begin(&mut self, _: &[String]) -> Result<(), ReportError> {
        Ok(())
    }
    fn push_row(&mut self, _: &[f64]) -> Result<(), ReportError> {
        Ok(())
    }
    fn finish(&mut self, _: Option<Rescale>) -> Result<(), ReportError> {
        Ok(())
    }
}

/// Streams the series as CSV (the format of [`Series::to_csv`]) into a spool file while the
/// run goes on, so the memory of a run does not grow with its length; once it is over,
/// [`CsvSink::write_to`] copies the CSV into the real output with the [`Rescale`] applied
/// (the only value that is not final when its row is written). The output is byte for byte
/// what [`Series::to_csv`] of the in-memory series writes. A new [`begin`](SeriesSink::begin)
/// truncates the spool: the CSV is that of the last series begun.
pub struct CsvSink {
    out: BufWriter<File>,
    width: usize,
    header_len: u64,
    rescale: Option<Rescale>,
    line: String,
}

impl std::fmt::Debug for CsvSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvSink")
            .field("width", &self.width)
            .field("rescale", &self.rescale)
            .finish()
    }
}

impl CsvSink {
    /// A sink writing into `spool`, a read-write file (e.g. [`tempfile::tempfile`], or
    /// [`OutputTarget::spool`](super::OutputTarget::spool)), which the sink owns: each
    /// [`begin`](SeriesSink::begin) truncates it and writes from its start.
    pub fn new(spool: File) -> CsvSink {
        CsvSink {
            out: BufWriter::with_capacity(1 << 16, spool),
            width: 0,
            header_len: 0,
            rescale: None,
            line: String::new(),
        }
    }

    /// Copies the CSV written so far into `w`, with the rescale given to
    /// [`finish`](SeriesSink::finish) applied to its column.
    pub fn write_to(self, w: &mut dyn Write) -> io::Result<()> {
        let mut spool = self.out.into_inner().map_err(|e| e.into_error())?;
        let Some(r) = self.rescale else {
            return super::copy_spool(&mut spool, w);
        };
        spool.rewind()?;
        let mut rd = BufReader::with_capacity(1 << 16, spool);
        let mut header = vec![0u8; self.header_len as usize];
        rd.read_exact(&mut header)?;
        w.write_all(&header)?;
        let mut src = String::new();
        let mut row = Vec::with_capacity(self.width);
        let mut line = String::new();
        loop {
            src.clear();
            if rd.read_line(&mut src)? == 0 {
                return Ok(());
            }
            row.clear();
            for field in src.trim_end_matches('\n').split(',') {
                row.push(field.parse::<f64>().map_err(|_| {
                    io::Error::new(
                        io::ErrorKind::InvalidData,
                        format!("series spool: {field:?} is not a number"),
                    )
                })?);
            }
            if let Some(v) = row.get_mut(r.column) {
                *v /= r.divisor;
            }
            csv_line(&mut line, &row);
            w.write_all(line.as_bytes())?;
        }
    }
}

impl SeriesSink for CsvSink {
    fn begin(&mut self, columns: &[String]) -> Result<(), ReportError> {
        let spool_err =
            |e: io::Error| ReportError::Csv(format!("cannot write the spool file: {e}"));
        // A new series: whatever an earlier one wrote goes (the spool is read from its start).
        self.out.flush().map_err(spool_err)?;
        let spool = self.out.get_mut();
        spool.set_len(0).map_err(spool_err)?;
        spool.rewind().map_err(spool_err)?;
        self.rescale = None;
        let header = csv_header(columns).map_err(|e| ReportError::Csv(e.to_string()))?;
        self.out.write_all(&header).map_err(spool_err)?;
        self.width = columns.len();
        self.header_len = header.len() as u64;
        Ok(())
    }
    fn push_row(&mut self, row: &[f64]) -> Result<(), ReportError> {
        if row.len() != self.width || row.is_empty() {
            return Err(ReportError::RowLength {
                expected: self.width,
                got: row.len(),
            });
        }
        csv_line(&mut self.line, row);
        self.out
            .write_all(self.line.as_bytes())
            .map_err(|e| ReportError::Csv(format!("cannot write the spool file: {e}")))
    }
    fn finish(&mut self, rescale: Option<Rescale>) -> Result<(), ReportError> {
        self.rescale = rescale;
        self.out
            .flush()
            .map_err(|e| ReportError::Csv(format!("cannot write the spool file: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Series {
        let mut s = Series::new(["time_s", "speed_mps", "soc", "battery_power_w"]);
        s.push_row(&[0.0, 0.0, 0.9, 0.0]).unwrap();
        s.push_row(&[0.1, 0.1 + 0.2, 0.899_999_999_7, -1234.5e3])
            .unwrap();
        s.push_row(&[1.0 / 3.0, 1e-300, f64::MIN_POSITIVE, 6.02e23])
            .unwrap();
        s
    }

    #[test]
    fn rows_and_columns() {
        let mut s = sample();
        assert_eq!(s.len(), 3);
        assert_eq!(s.width(), 4);
        assert_eq!(
            s.column("soc").unwrap(),
            vec![0.9, 0.899_999_999_7, f64::MIN_POSITIVE]
        );
        assert_eq!(s.time(), vec![0.0, 0.1, 1.0 / 3.0]);
        assert!(s.column("nope").is_none());
        assert_eq!(s.row(1).unwrap()[3], -1234.5e3);
        assert_eq!(s.last_row().unwrap()[3], 6.02e23);
        assert!(s.row(3).is_none());
        assert_eq!(s.iter_rows().count(), 3);
        let e = s.push_row(&[1.0, 2.0]).unwrap_err();
        assert!(
            matches!(
                e,
                ReportError::RowLength {
                    expected: 4,
                    got: 2
                }
            ),
            "{e}"
        );
        assert_eq!(s.len(), 3);
        assert!(Series::new(Vec::<String>::new()).push_row(&[]).is_err());
        assert!(Series::new(["time_s"]).is_empty());
    }

    #[test]
    fn csv_round_trips_exactly_and_is_deterministic() {
        let s = sample();
        let mut buf = Vec::new();
        s.to_csv(&mut buf).unwrap();
        let text = String::from_utf8(buf.clone()).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next().unwrap(),
            "time_s,speed_mps,soc,battery_power_w"
        );
        assert_eq!(lines.next().unwrap(), "0,0,0.9,0");
        assert_eq!(
            lines.next().unwrap(),
            "0.1,0.30000000000000004,0.8999999997,-1234500"
        );
        assert!(text.ends_with('\n'));
        let back = Series::from_csv(text.as_bytes()).unwrap();
        assert_eq!(back, s);
        let mut again = Vec::new();
        back.to_csv(&mut again).unwrap();
        assert_eq!(again, buf);
    }

    #[test]
    fn awkward_column_names_are_quoted_and_bad_csv_is_reported() {
        let mut s = Series::new(["time_s", "a,b"]);
        s.push_row(&[1.0, 2.0]).unwrap();
        let mut buf = Vec::new();
        s.to_csv(&mut buf).unwrap();
        assert!(String::from_utf8_lossy(&buf).starts_with("time_s,\"a,b\"\n"));
        assert_eq!(Series::from_csv(&buf[..]).unwrap(), s);

        let e = Series::from_csv("time_s,x\n0,abc\n".as_bytes()).unwrap_err();
        assert!(e.to_string().contains("abc"), "{e}");
    }

    #[test]
    fn csv_sink_streams_the_same_bytes_as_to_csv_with_the_rescale_applied() {
        let s = sample();
        for rescale in [
            None,
            Some(Rescale {
                column: 3,
                divisor: 0.745,
            }),
        ] {
            let mut sink = CsvSink::new(tempfile::tempfile().unwrap());
            let mut mem = Series::default();
            for k in [&mut sink as &mut dyn SeriesSink, &mut mem] {
                k.begin(&s.columns).unwrap();
                for r in s.iter_rows() {
                    k.push_row(r).unwrap();
                }
                k.finish(rescale).unwrap();
            }
            let mut streamed = Vec::new();
            sink.write_to(&mut streamed).unwrap();
            let mut expected = Vec::new();
            mem.to_csv(&mut expected).unwrap();
            assert_eq!(
                String::from_utf8(streamed).unwrap(),
                String::from_utf8(expected).unwrap()
            );
            if rescale.is_some() {
                assert_eq!(mem.row(1).unwrap()[3], -1234.5e3 / 0.745);
            }
        }
        let mut sink = CsvSink::new(tempfile::tempfile().unwrap());
        sink.begin(&sample().columns).unwrap();
        assert!(matches!(
            sink.push_row(&[1.0]),
            Err(ReportError::RowLength { expected: 4, .. })
        ));
    }

    #[test]
    fn begin_starts_a_new_series_in_every_sink() {
        let first = sample();
        let mut second = Series::new(["time_s", "x"]);
        second.push_row(&[0.0, 7.5]).unwrap();
        second.push_row(&[1.0, -2.0]).unwrap();
        let rescale = Rescale {
            column: 1,
            divisor: 2.0,
        };
        let mut csv = CsvSink::new(tempfile::tempfile().unwrap());
        let mut mem = Series::default();
        for k in [&mut csv as &mut dyn SeriesSink, &mut mem] {
            // A first series, finished with a rescale, then a longer one begun and left
            // unfinished: neither may leave anything behind.
            k.begin(&second.columns).unwrap();
            for r in second.iter_rows() {
                k.push_row(r).unwrap();
            }
            k.finish(Some(rescale)).unwrap();
            k.begin(&first.columns).unwrap();
            for r in first.iter_rows().chain(first.iter_rows()) {
                k.push_row(r).unwrap();
            }
            k.begin(&second.columns).unwrap();
            for r in second.iter_rows() {
                k.push_row(r).unwrap();
            }
            k.finish(None).unwrap();
        }
        assert_eq!(mem, second);
        let mut streamed = Vec::new();
        csv.write_to(&mut streamed).unwrap();
        assert_eq!(
            String::from_utf8(streamed).unwrap(),
            "time_s,x\n0,7.5\n1,-2\n"
        );
    }

    #[test]
    fn csv_file_is_written_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("series.csv");
        sample().write_csv_file(&p).unwrap();
        let back = Series::from_csv(std::fs::File::open(&p).unwrap()).unwrap();
        assert_eq!(back, sample());
    }

    #[test]
    fn column_units_follow_the_suffixes() {
        for (name, unit) in [
            ("time_s", Some("s")),
            ("speed_mps", Some("m/s")),
            ("position_m", Some("m")),
            ("fuel_l", Some("L")),
            ("battery.current_a", Some("A")),
            ("battery.voltage_v", Some("V")),
            ("battery.temperature_c", Some("°C")),
            ("wheels.unserved_j", Some("J")),
            ("engine.fuel_used_kg", Some("kg")),
            ("motor.shaft_w", Some("W")),
            ("x.accel_mps2", Some("m/s²")),
            ("soc", Some("1")),
            ("road.grade", Some("1")),
            ("engine.on", Some("0/1")),
            ("controller.mode", Some("code")),
            ("x.something", None),
            ("_s", None),
        ] {
            assert_eq!(column_unit(name), unit, "{name}");
        }
    }
}
