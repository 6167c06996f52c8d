//! The recorded time series: named `f64` columns, stored row-major.
//!
//! By convention the first column is `time_s` and every column name carries its SI unit
//! (`speed_mps`, `soc`, `battery_power_w`, …). The CSV form is a header line followed by one
//! line per row; numbers use Rust's `Display` for `f64`, the shortest text that parses back to
//! the identical value, so the output is deterministic and round-trips exactly
//! ([`Series::from_csv`]).

use std::io::{self, Read, Write};
use std::path::Path;

use super::{write_atomic, ReportError};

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
        {
            let mut header = csv::WriterBuilder::new()
                .terminator(csv::Terminator::Any(b'\n'))
                .from_writer(&mut w);
            header
                .write_record(&self.columns)
                .map_err(io::Error::from)?;
            header.flush()?;
        }
        let mut line = String::with_capacity(16 * self.width());
        for row in self.iter_rows() {
            use std::fmt::Write as _;
            line.clear();
            for (k, v) in row.iter().enumerate() {
                if k > 0 {
                    line.push(',');
                }
                let _ = write!(line, "{v}");
            }
            line.push('\n');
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
    fn csv_file_is_written_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("series.csv");
        sample().write_csv_file(&p).unwrap();
        let back = Series::from_csv(std::fs::File::open(&p).unwrap()).unwrap();
        assert_eq!(back, sample());
    }
}
