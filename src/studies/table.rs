//! The sweep table: one row per (point, cycle) — `point`, `cycle`, one column per parameter,
//! `status`, then the numeric keys of the run summary, nested objects flattened with dots
//! (`energy_kwh.aero`) and array elements by index (`packs.0.soc_final`).

use serde_json::Value;

use crate::report::Summary;

/// Summary keys left out of sweep rows: the wall time differs from run to run (a sweep's
/// output is byte-identical whatever the thread count), and warnings are in `status`.
pub const EXCLUDED_KEYS: [&str; 2] = ["wall_s", "warnings"];

/// A number as a table cell: an integral value below 10¹⁵ in magnitude without a fraction
/// (`1400`, `12972`), any other the shortest text that reads back as the same `f64`
/// (`0.3`, `1.5e-15`). Not finite: the empty cell.
pub fn number(x: f64) -> String {
    if !x.is_finite() {
        String::new()
    } else if x == x.trunc() && x.abs() < 1e15 {
        // -0.0 is written 0: the same cell whichever zero a run ends with.
        format!("{}", x as i64)
    } else {
        format!("{x:?}")
    }
}

/// The numeric leaves of a summary, `(dotted key, value)` in key order; `null` leaves are
/// kept as `None` (a key with no value in this run, `soc_final` without a battery).
pub fn numeric_leaves(summary: &Summary) -> Vec<(String, Option<f64>)> {
    let mut out = Vec::new();
    if let Ok(Value::Object(obj)) = serde_json::to_value(summary) {
        for (k, v) in obj {
            if !EXCLUDED_KEYS.contains(&k.as_str()) {
                flatten(&k, &v, &mut out);
            }
        }
    }
    out
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Option<f64>)>) {
    match v {
        Value::Number(n) => out.push((prefix.to_string(), n.as_f64())),
        Value::Null => out.push((prefix.to_string(), None)),
        Value::Object(obj) => {
            for (k, v) in obj {
                flatten(&format!("{prefix}.{k}"), v, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                flatten(&format!("{prefix}.{i}"), v, out);
            }
        }
        Value::Bool(_) | Value::String(_) => {}
    }
}

/// The header of a sweep table.
pub fn header(parameters: &[String], metrics: &[String]) -> Vec<String> {
    let mut h = Vec::with_capacity(3 + parameters.len() + metrics.len());
    h.push("point".to_string());
    h.push("cycle".to_string());
    h.extend(parameters.iter().cloned());
    h.push("status".to_string());
    h.extend(metrics.iter().cloned());
    h
}

/// One row of a sweep table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The point's index in the study.
    pub point: u64,
    /// The cycle, as the study names it.
    pub cycle: String,
    /// The parameter cells.
    pub params: Vec<String>,
    /// `ok`, or why not (the error, or the run's warnings).
    pub status: String,
    /// One cell per metric column (empty where there is no value).
    pub metrics: Vec<String>,
}

impl Row {
    /// The cells after `point`, in [`header`] order: `cycle`, the parameters, `status`, the
    /// metrics.
    pub fn cells(&self) -> impl Iterator<Item = &str> + '_ {
        std::iter::once(self.cycle.as_str())
            .chain(self.params.iter().map(String::as_str))
            .chain(std::iter::once(self.status.as_str()))
            .chain(self.metrics.iter().map(String::as_str))
    }
}

/// Writes `row`, its cells in header order.
pub fn write_row<W: std::io::Write>(w: &mut csv::Writer<W>, row: &Row) -> csv::Result<()> {
    let point = row.point.to_string();
    w.write_record(std::iter::once(point.as_str()).chain(row.cells()))
}

/// A status message on one line: control characters (a newline in an error) become spaces.
pub fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_exactly() {
        for x in [
            0.0,
            1400.0,
            -3.0,
            0.1,
            1.0 / 3.0,
            1.5e-15,
            6.02e23,
            1e15,
            -2.5e-300,
        ] {
            let s = number(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
        assert_eq!(number(1400.0), "1400");
        assert_eq!(number(-0.0), "0");
        assert_eq!(number(0.25), "0.25");
        assert_eq!(number(f64::NAN), "");
    }

    #[test]
    fn rows_are_written_in_header_order() {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(header(&["a.x".into()], &["m".into()]))
            .unwrap();
        let row = Row {
            point: 3,
            cycle: "udds".into(),
            params: vec!["1400".into()],
            status: "failed, badly".into(),
            metrics: vec![String::new()],
        };
        write_row(&mut w, &row).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(
            text,
            "point,cycle,a.x,status,m\n3,udds,1400,\"failed, badly\",\n"
        );
    }
}
