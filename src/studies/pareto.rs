//! The non-dominated (Pareto) rows of a sweep's or an optimisation's table
//! (`evdevs pareto`): for objectives each minimised or maximised, the rows no other row beats
//! on one objective without losing on another.

use std::io::Read;
use std::path::{Path, PathBuf};

/// Whether an objective is minimised or maximised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sense {
    /// Smaller is better.
    Minimize,
    /// Larger is better.
    Maximize,
}

/// One objective: a column of the table and its sense.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Objective {
    /// The column name, as in the table's header.
    pub column: String,
    /// Minimised or maximised.
    pub sense: Sense,
}

/// Why a table's front cannot be computed. Each message names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ParetoError {
    /// The table cannot be read as CSV with a header.
    #[error("{}: {message}", path.display())]
    Read {
        /// The table.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// No objective given.
    #[error("give at least one --minimize or --maximize column")]
    NoObjective,
    /// An objective (or the cycle filter) names a column the table does not have.
    #[error("{}: no column `{column}`{hint}", path.display())]
    UnknownColumn {
        /// The table.
        path: PathBuf,
        /// The column asked for.
        column: String,
        /// `; did you mean …?` or the list of columns.
        hint: String,
    },
    /// No row has a finite value for every objective (with status `ok`, on the cycle asked).
    #[error("{}: no row has status ok and a number in every objective column{cycle}", path.display())]
    NoRows {
        /// The table.
        path: PathBuf,
        /// ` on cycle X`, when filtered.
        cycle: String,
    },
}

/// The front of a table.
#[derive(Clone, Debug, PartialEq)]
pub struct Front {
    /// The table's header.
    pub header: Vec<String>,
    /// The non-dominated rows, in the table's order (all their cells).
    pub rows: Vec<Vec<String>>,
    /// Their objective values, one inner vector per row in objective order.
    pub values: Vec<Vec<f64>>,
    /// Every candidate row's objective values (front or not), for a plot.
    pub all: Vec<Vec<f64>>,
    /// Rows left out: status not `ok`, another cycle, an objective cell not a finite number,
    /// or (in an optimisation's history) infeasible or a repeat.
    pub skipped: usize,
}

/// `a` dominates `b` (both oriented so that smaller is better): no worse anywhere, better
/// somewhere.
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// The indices of the non-dominated rows of `values` (smaller is better in every column), in
/// order. Equal rows are all kept.
pub fn non_dominated(values: &[Vec<f64>]) -> Vec<usize> {
    (0..values.len())
        .filter(|&i| !values.iter().any(|o| dominates(o, &values[i])))
        .collect()
}

/// The front of the CSV table `csv` (read from `path`, for messages) for `objectives`,
/// considering the rows whose `status` (if the table has one) is `ok`, whose `cycle` is
/// `cycle` (when given) and whose objective cells are finite numbers; in an optimisation's
/// history, only the feasible rows (`feasible` is `true`) that are not repeats (`repeat_of`
/// empty).
pub fn pareto_front(
    csv: &mut dyn Read,
    path: &Path,
    objectives: &[Objective],
    cycle: Option<&str>,
) -> Result<Front, ParetoError> {
    if objectives.is_empty() {
        return Err(ParetoError::NoObjective);
    }
    let read_err = |e: csv::Error| ParetoError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut rd = csv::ReaderBuilder::new().has_headers(true).from_reader(csv);
    let header: Vec<String> = rd
        .headers()
        .map_err(read_err)?
        .iter()
        .map(String::from)
        .collect();
    let column = |name: &str| column_index(&header, name, path);
    let cols = objectives
        .iter()
        .map(|o| column(&o.column))
        .collect::<Result<Vec<_>, _>>()?;
    let status = header.iter().position(|h| h == "status");
    let feasible = header.iter().position(|h| h == "feasible");
    let repeat_of = header.iter().position(|h| h == "repeat_of");
    let cycle_col = match cycle {
        Some(_) => Some(column("cycle")?),
        None => None,
    };
    let (mut rows, mut all, mut skipped) = (Vec::new(), Vec::new(), 0);
    for rec in rd.records() {
        let rec = rec.map_err(read_err)?;
        let ok = status.map_or(true, |i| rec.get(i) == Some("ok"))
            && feasible.map_or(true, |i| rec.get(i) == Some("true"))
            && repeat_of.map_or(true, |i| rec.get(i) == Some(""))
            && cycle_col.map_or(true, |i| rec.get(i) == cycle);
        let v: Option<Vec<f64>> = cols
            .iter()
            .zip(objectives)
            .map(|(&i, o)| {
                let x = rec
                    .get(i)?
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())?;
                Some(if o.sense == Sense::Maximize { -x } else { x })
            })
            .collect();
        match v {
            Some(v) if ok => {
                rows.push(rec.iter().map(String::from).collect::<Vec<_>>());
                all.push(v);
            }
            _ => skipped += 1,
        }
    }
    if rows.is_empty() {
        return Err(ParetoError::NoRows {
            path: path.to_path_buf(),
            cycle: cycle.map_or(String::new(), |c| format!(" on cycle {c}")),
        });
    }
    let keep = non_dominated(&all);
    let unorient = |v: &Vec<f64>| -> Vec<f64> {
        v.iter()
            .zip(objectives)
            .map(|(x, o)| if o.sense == Sense::Maximize { -x } else { *x })
            .collect()
    };
    Ok(Front {
        header,
        rows: keep.iter().map(|&i| rows[i].clone()).collect(),
        values: keep.iter().map(|&i| unorient(&all[i])).collect(),
        all: all.iter().map(unorient).collect(),
        skipped,
    })
}

/// The index of column `name`, or an error naming the closest columns.
fn column_index(header: &[String], name: &str, path: &Path) -> Result<usize, ParetoError> {
    if let Some(i) = header.iter().position(|h| h == name) {
        return Ok(i);
    }
    let mut close: Vec<(usize, &str)> = header
        .iter()
        .map(|h| (strsim::levenshtein(h, name), h.as_str()))
        .filter(|(d, h)| *d <= 3 || h.contains(name))
        .collect();
    close.sort();
    close.truncate(5);
    let hint = if close.is_empty() {
        format!(" (the columns: {})", header.join(", "))
    } else {
        let names: Vec<&str> = close.iter().map(|(_, h)| *h).collect();
        format!("; did you mean {}?", names.join(", "))
    };
    Err(ParetoError::UnknownColumn {
        path: path.to_path_buf(),
        column: name.to_string(),
        hint,
    })
}

/// The front as CSV: the table's header and the front's rows.
pub fn front_csv(f: &Front) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&f.header)?;
    for r in &f.rows {
        w.write_record(r)?;
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// An SVG of two objectives: every candidate row (grey) and the front (red, joined in order of
/// the first objective). `None` unless there are exactly two objectives.
pub fn render_front_svg(f: &Front, objectives: &[Objective]) -> Option<Result<String, String>> {
    use plotters::prelude::*;
    if objectives.len() != 2 {
        return None;
    }
    let range = |k: usize| {
        let (lo, hi) = f
            .all
            .iter()
            .map(|v| v[k])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
        let pad = ((hi - lo) * 0.05).max(1e-9 * hi.abs().max(1.0));
        (lo - pad)..(hi + pad)
    };
    let mut front: Vec<(f64, f64)> = f.values.iter().map(|v| (v[0], v[1])).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut buf = String::new();
    let draw = |buf: &mut String| -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::with_string(buf, (800, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Pareto front: {} rows of {}", f.rows.len(), f.all.len()),
                ("sans-serif", 20),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(range(0), range(1))?;
        chart
            .configure_mesh()
            .x_desc(objectives[0].column.as_str())
            .y_desc(objectives[1].column.as_str())
            .draw()?;
        let grey = RGBColor(170, 170, 170);
        chart.draw_series(
            f.all
                .iter()
                .map(|v| Circle::new((v[0], v[1]), 3, grey.filled())),
        )?;
        chart.draw_series(LineSeries::new(front.iter().copied(), RED.stroke_width(2)))?;
        chart.draw_series(front.iter().map(|&p| Circle::new(p, 4, RED.filled())))?;
        root.present()?;
        Ok(())
    };
    Some(draw(&mut buf).map(|()| buf).map_err(|e| e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(c: &str, sense: Sense) -> Objective {
        Objective {
            column: c.into(),
            sense,
        }
    }

    const TABLE: &str = "point,cycle,mass,status,fuel,t60\n\
        0,udds,1,ok,5.0,9.0\n\
        1,udds,2,ok,4.0,10.0\n\
        2,udds,3,ok,4.5,10.5\n\
        3,udds,4,ok,6.0,8.0\n\
        4,udds,5,failed,1.0,1.0\n\
        5,udds,6,ok,,7.0\n\
        6,hwfet,7,ok,3.0,12.0\n\
        7,udds,8,ok,4.0,10.0\n";

    fn front(objs: &[Objective], cycle: Option<&str>) -> Front {
        pareto_front(&mut TABLE.as_bytes(), Path::new("t.csv"), objs, cycle).unwrap()
    }

    #[test]
    fn the_front_of_a_hand_made_table() {
        let f = front(
            &[obj("fuel", Sense::Minimize), obj("t60", Sense::Minimize)],
            Some("udds"),
        );
        let points: Vec<&str> = f.rows.iter().map(|r| r[0].as_str()).collect();
        // 2 is dominated by 1; 4 failed; 5 has no fuel; 6 is another cycle; 1 and 7 tie.
        assert_eq!(points, ["0", "1", "3", "7"]);
        assert_eq!(f.values[1], vec![4.0, 10.0]);
        assert_eq!(f.skipped, 3);
        // Without the cycle filter, 6 joins (least fuel).
        let f = front(
            &[obj("fuel", Sense::Minimize), obj("t60", Sense::Minimize)],
            None,
        );
        assert!(f.rows.iter().any(|r| r[0] == "6"));
        // Maximising t60 instead: 2 (most fuel-efficient of the slow ones) survives.
        let f = front(
            &[obj("fuel", Sense::Minimize), obj("t60", Sense::Maximize)],
            Some("udds"),
        );
        let points: Vec<&str> = f.rows.iter().map(|r| r[0].as_str()).collect();
        assert_eq!(points, ["1", "2", "7"]);
        assert!(front_csv(&f)
            .unwrap()
            .starts_with("point,cycle,mass,status,fuel,t60\n1,udds"));
    }

    #[test]
    fn an_optimisation_history_gives_its_feasible_first_evaluations() {
        let history = "evaluation,x,status,repeat_of,feasible,violation,fuel,t60\n\
            0,1,ok,,true,0,5.0,9.0\n\
            1,2,ok,,false,0.2,1.0,1.0\n\
            2,3,ok,,true,0,4.0,10.0\n\
            3,3,ok,2,true,0,4.0,10.0\n";
        let objs = [obj("fuel", Sense::Minimize), obj("t60", Sense::Minimize)];
        let f = pareto_front(&mut history.as_bytes(), Path::new("h.csv"), &objs, None).unwrap();
        let points: Vec<&str> = f.rows.iter().map(|r| r[0].as_str()).collect();
        // 1 is infeasible and 3 repeats 2: both left out.
        assert_eq!(points, ["0", "2"]);
        assert_eq!(f.skipped, 2);
    }

    #[test]
    fn one_objective_keeps_the_best_rows_and_dominance_is_strict() {
        let f = front(&[obj("fuel", Sense::Minimize)], None);
        assert_eq!(f.rows.len(), 1);
        assert_eq!(f.rows[0][0], "6");
        assert!(dominates(&[1.0, 2.0], &[1.0, 3.0]));
        assert!(!dominates(&[1.0, 2.0], &[1.0, 2.0]));
        assert!(!dominates(&[0.0, 3.0], &[1.0, 2.0]));
    }

    #[test]
    fn errors_name_the_file_and_the_column() {
        let e = pareto_front(
            &mut TABLE.as_bytes(),
            Path::new("t.csv"),
            &[obj("fule", Sense::Minimize)],
            None,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("t.csv") && e.to_string().contains("did you mean fuel"),
            "{e}"
        );
        let e = pareto_front(&mut TABLE.as_bytes(), Path::new("t.csv"), &[], None).unwrap_err();
        assert!(matches!(e, ParetoError::NoObjective));
        let e = pareto_front(
            &mut TABLE.as_bytes(),
            Path::new("t.csv"),
            &[obj("fuel", Sense::Minimize)],
            Some("nedc"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("on cycle nedc"), "{e}");
    }

    #[test]
    fn two_objectives_plot() {
        let objs = [obj("fuel", Sense::Minimize), obj("t60", Sense::Minimize)];
        let svg = render_front_svg(&front(&objs, None), &objs)
            .unwrap()
            .unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(render_front_svg(&front(&objs[..1], None), &objs[..1]).is_none());
    }
}
