//! The convergence plot of a search: the best feasible objective against the number of
//! evaluations, over every feasible evaluation's objective; with no feasible point yet, the
//! least violation so far.

use super::evaluate::Evaluation;
use super::spec::{Objective, OptimizeStudy};

/// The SVG of the convergence of `history` (errors of the drawing as text).
pub fn render_convergence_svg(
    study: &OptimizeStudy,
    history: &[Evaluation],
) -> Result<String, String> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| format!("convergence plot: {e}");
    let key = study.objective.key();
    let better = |a: f64, b: f64| match study.objective {
        Objective::Minimize(_) => a < b,
        Objective::Maximize(_) => a > b,
    };
    // The best feasible objective after each evaluation, and each feasible point.
    let mut best: Option<f64> = None;
    let mut line = Vec::new();
    let mut points = Vec::new();
    let mut least: Option<f64> = None;
    let mut violation = Vec::new();
    for (i, e) in history.iter().enumerate() {
        let x = (i + 1) as f64;
        if let (true, Some(f)) = (e.feasible, e.objective) {
            points.push((x, f));
            if best.map_or(true, |b| better(f, b)) {
                best = Some(f);
            }
        }
        if let Some(b) = best {
            line.push((x, b));
        }
        if e.ran() && least.map_or(true, |l| e.violation < l) {
            least = Some(e.violation);
        }
        if let Some(l) = least {
            violation.push((x, l));
        }
    }
    let feasible = !points.is_empty();
    let (series, y_desc, caption) = if feasible {
        (
            &points,
            key.to_string(),
            format!("{}: best feasible {key}", study.path.display()),
        )
    } else {
        (
            &violation,
            "least total relative violation [-]".to_string(),
            format!("{}: no feasible point", study.path.display()),
        )
    };
    let values = series.iter().map(|p| p.1);
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.05).max(hi.abs().max(1e-9) * 1e-3);
    let n = history.len().max(1) as f64;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..n + 1.0, (lo - pad)..(hi + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("evaluations")
            .y_desc(y_desc)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(&e))?;
        if feasible {
            let grey = RGBColor(150, 150, 150);
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 2, grey.filled())))
                .map_err(|e| err(&e))?
                .label("feasible evaluation")
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, grey.filled()));
            chart
                .draw_series(LineSeries::new(line.iter().copied(), BLUE.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label("best so far")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        } else {
            chart
                .draw_series(LineSeries::new(
                    violation.iter().copied(),
                    RED.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label("least violation so far")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(buf)
}
