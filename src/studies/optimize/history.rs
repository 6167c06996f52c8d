//! The history table: one row per evaluation, in evaluation order — `evaluation`, one column
//! per variable, `status`, `repeat_of`, `feasible`, `violation`, the objective (and its value
//! on each cycle, `<key>@<cycle>`, when it is a summary key of several cycles), then one
//! column per constraint. Written to `<out>.partial` as the evaluations finish and renamed
//! when the study ends; `--resume` reads it back ([`read`]).

use std::path::Path;

use crate::studies::table::number;
use crate::studies::StudyError;

use super::evaluate::Evaluation;
use super::spec::OptimizeStudy;

/// The header of the history of `study`; `per_cycle` says whether the objective has a column
/// per cycle.
pub fn header(study: &OptimizeStudy, per_cycle: bool) -> Vec<String> {
    let mut h = vec!["evaluation".to_string()];
    h.extend(study.variables.iter().map(|v| v.path.clone()));
    for c in ["status", "repeat_of", "feasible", "violation"] {
        h.push(c.to_string());
    }
    let key = study.objective.key();
    h.push(key.to_string());
    if per_cycle {
        h.extend(study.cycles.iter().map(|(c, _)| format!("{key}@{c}")));
    }
    for (i, c) in study.constraints.iter().enumerate() {
        let clash = c.key == key
            || study
                .constraints
                .iter()
                .enumerate()
                .any(|(j, d)| j != i && d.key == c.key);
        h.push(if clash {
            format!("{} ({})", c.key, c.bound.text())
        } else {
            c.key.clone()
        });
    }
    h
}

fn opt(v: Option<f64>) -> String {
    v.map(number).unwrap_or_default()
}

/// The cells of `e`'s row.
pub fn cells(e: &Evaluation) -> Vec<String> {
    let mut c = vec![e.index.to_string()];
    c.extend(e.values.iter().map(|&x| number(x)));
    c.push(crate::studies::table::one_line(&e.status));
    c.push(e.repeat_of.map(|k| k.to_string()).unwrap_or_default());
    c.push(e.feasible.to_string());
    c.push(if e.ran() {
        number(e.violation)
    } else {
        String::new()
    });
    c.push(opt(e.objective));
    c.extend(e.per_cycle.iter().map(|v| opt(*v)));
    c.extend(e.constraints.iter().map(|v| opt(*v)));
    c
}

/// What `--resume` found: the evaluations of the file, in order, and the length in bytes of
/// the part that holds them (a row cut short by a kill is dropped).
pub struct Resumed {
    /// The evaluations.
    pub evaluations: Vec<Evaluation>,
    /// Bytes up to the end of the last complete row.
    pub bytes: u64,
}

/// Reads the history at `path` written for `study` (`header` its expected header).
pub fn read(study: &OptimizeStudy, path: &Path, header: &[String]) -> Result<Resumed, StudyError> {
    let bad = |message: String| StudyError::Table {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|error| StudyError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    // Rows end with a newline: a last line without one was cut short by a kill.
    let body = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(body.as_bytes());
    let mut rec = csv::StringRecord::new();
    let got = r.read_record(&mut rec).map_err(|e| bad(e.to_string()))?;
    if !got || rec.iter().ne(header.iter().map(String::as_str)) {
        return Err(bad(format!(
            "its header is not that of this study's history ({}); it was written for another \
             study: remove it, or run without --resume",
            header.join(",")
        )));
    }
    let mut bytes = r.position().byte();
    let n = study.variables.len();
    let per_cycle = header.len() - (6 + n + study.constraints.len());
    let mut evaluations: Vec<Evaluation> = Vec::new();
    loop {
        match r.read_record(&mut rec) {
            Ok(false) => break,
            // A row cut short (the process was killed while writing it): dropped.
            Ok(true) if rec.len() == header.len() => {}
            Ok(true) => {
                return Err(bad(format!(
                    "line {}: {} cells where the header has {}",
                    rec.position().map_or(0, |p| p.line()),
                    rec.len(),
                    header.len()
                )))
            }
            Err(e) => return Err(bad(e.to_string())),
        }
        let end = r.position().byte();
        let at = evaluations.len() as u64;
        let line = rec.position().map_or(0, |p| p.line());
        let num = |s: &str| -> Result<Option<f64>, StudyError> {
            if s.is_empty() {
                return Ok(None);
            }
            s.parse::<f64>()
                .map(Some)
                .map_err(|_| bad(format!("line {line}: {s:?} is not a number")))
        };
        if rec.get(0) != Some(at.to_string().as_str()) {
            return Err(bad(format!(
                "line {line}: evaluation {:?} where {at} was expected",
                rec.get(0).unwrap_or("")
            )));
        }
        let mut values = Vec::with_capacity(n);
        for i in 0..n {
            values.push(
                num(&rec[1 + i])?
                    .ok_or_else(|| bad(format!("line {line}: a variable has no value")))?,
            );
        }
        let status = rec[1 + n].to_string();
        let repeat_of = match &rec[2 + n] {
            "" => None,
            s => Some(
                s.parse::<u64>()
                    .map_err(|_| bad(format!("line {line}: repeat_of {s:?}")))?,
            ),
        };
        let objective = num(&rec[5 + n])?;
        let mut k = 6 + n;
        let mut pc = Vec::with_capacity(per_cycle);
        for _ in 0..per_cycle {
            pc.push(num(&rec[k])?);
            k += 1;
        }
        let mut constraints = Vec::with_capacity(study.constraints.len());
        for _ in 0..study.constraints.len() {
            constraints.push(num(&rec[k])?);
            k += 1;
        }
        let mut e = Evaluation::from_parts(study, at, values, status, pc, objective, constraints);
        e.repeat_of = repeat_of;
        if cells(&e).iter().ne(rec.iter()) {
            return Err(bad(format!(
                "line {line}: the row does not read back as written (edited by hand, written by \
                 another version, or the study's constraints changed): run afresh without \
                 --resume"
            )));
        }
        evaluations.push(e);
        bytes = end;
    }
    Ok(Resumed { evaluations, bytes })
}
