//! SVG plots of a sweep table (`evdevs sweep … --plot`): a metric against one or two
//! parameter columns, one line or one panel per cycle.
//!
//! The table is the sweep's CSV (`point,cycle,<parameters…>,status,<metrics…>`, see
//! [`parquet`](super::parquet)). Only rows whose `status` is `ok` and whose metric cell holds a
//! finite number are drawn; how many rows were left out, and why, is said in a note under the
//! title. A parameter cell is a number, or the RON of a one-number newtype
//! (`EnergyWh(60000.0)` plots at 60000); any other RON is text.
//!
//! * One parameter: the metric against the parameter, one line with markers per cycle, sorted
//!   by x. When other parameters vary too, every point gets a marker and the line joins the
//!   mean at each x. A text parameter becomes a categorical axis (its values in table order).
//! * Two parameters (both numeric): one panel per cycle, with one colour scale (viridis, with a
//!   colour bar) shared by all panels. When the points form a grid (every combination of the
//!   two parameters' values occurs, as with `sampling: Grid`) each panel is a heat map: a cell
//!   per combination, spanning half-way to its neighbours, coloured by the mean metric of its
//!   points (grey when it has none). Otherwise (`LatinHypercube`) each panel is a scatter of
//!   the points coloured by the metric.
//!
//! Rendered with plotters' `SVGBackend` into a string, in the style of the run plot
//! ([`report::plot`](crate::report::plot)).

use std::collections::HashSet;
use std::io::Read;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Width of a one-parameter plot \[px\].
const WIDTH: u32 = 1000;
/// Width of the legend column of a one-parameter plot \[px\].
const LEGEND_W: u32 = 150;
/// Height of the plot area of a one-parameter plot \[px\].
const CHART_H: u32 = 560;
/// Height of the title band \[px\].
const TITLE_H: u32 = 56;
/// Height of the note line under the title \[px\].
const NOTE_H: u32 = 24;
/// Size of one panel of a two-parameter plot \[px\].
const PANEL_W: u32 = 460;
/// See [`PANEL_W`].
const PANEL_H: u32 = 390;
/// Most panels side by side.
const PANEL_COLS: usize = 3;
/// Width of the colour bar column \[px\].
const BAR_W: u32 = 170;
/// Font size of tick labels \[px\].
const LABEL_PX: u32 = 15;
/// Font size of axis descriptions \[px\].
const DESC_PX: u32 = 17;
/// Colour of a heat-map cell without an ok point.
const NO_DATA: RGBColor = RGBColor(225, 225, 225);

/// Line colours, in order: those of the run plot.
use crate::report::plot::PALETTE;

/// An error plotting a sweep table.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Not one or two parameter columns.
    #[error("a sweep plot takes 1 or 2 parameters, not {0}")]
    ParamCount(usize),
    /// A parameter or the metric names no column of the table.
    #[error("the table has no column {name:?}{}", hint(.suggestion))]
    UnknownColumn {
        /// The name asked for.
        name: String,
        /// The nearest column name, if one is close.
        suggestion: Option<String>,
    },
    /// The table lacks one of the sweep table's fixed columns.
    #[error("not a sweep table: it has no {0:?} column")]
    NotASweepTable(&'static str),
    /// An axis of a two-parameter plot whose values are not numbers.
    #[error("parameter {column:?} has the value {value:?}, which is not a number: a two-parameter plot needs numeric axes")]
    NonNumericParameter {
        /// The parameter column.
        column: String,
        /// Its first value that is not a number.
        value: String,
    },
    /// A metric cell of an ok row that is not a number.
    #[error("line {line}: metric {column:?} has the value {value:?}, which is not a number")]
    NonNumericMetric {
        /// The metric column.
        column: String,
        /// The CSV line (1 = the header).
        line: u64,
        /// The cell.
        value: String,
    },
    /// No row has the status `ok`.
    #[error("nothing to plot: none of the {rows} rows has the status ok")]
    NoOkRow {
        /// Rows in the table.
        rows: usize,
    },
    /// Ok rows exist but none has a value of the metric.
    #[error("nothing to plot: none of the {ok} ok rows has a value of {metric:?}")]
    NoValue {
        /// The metric column.
        metric: String,
        /// Rows with the status `ok`.
        ok: usize,
    },
    /// The CSV could not be read.
    #[error("reading the sweep table: {0}")]
    Csv(#[from] csv::Error),
    /// plotters failed to draw.
    #[error("drawing the sweep plot: {0}")]
    Draw(String),
}

fn hint(s: &Option<String>) -> String {
    s.as_ref()
        .map(|s| format!(" (did you mean {s:?}?)"))
        .unwrap_or_default()
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// An SVG of a sweep table: `params` are the parameter columns to plot against (1 or 2),
/// `metric` the metric column. One parameter: metric against the parameter, one line (with
/// markers) per cycle, sorted by x. Two parameters: one panel per cycle, a heat map when the
/// points form a grid (each cell coloured by the metric, a colour bar with the metric's
/// scale), a scatter coloured by the metric otherwise (Latin hypercube). Rows whose status is
/// not `ok` are left out (and counted in a note under the title). Errors: 0 or >2 params, an
/// unknown column, a non-numeric parameter for a two-parameter plot, no ok row.
pub fn render_sweep_svg(
    csv: &mut dyn Read,
    params: &[String],
    metric: &str,
    title: &str,
) -> Result<String, PlotError> {
    if params.is_empty() || params.len() > 2 {
        return Err(PlotError::ParamCount(params.len()));
    }
    let table = Table::read(csv, params, metric)?;
    let mut labels = Labels {
        title,
        note: table.note(metric),
        params,
        metric,
    };
    if params.len() == 1 {
        return render_lines(&table, &Axis::of(&table, 0), &mut labels);
    }
    let xs = numeric_axis(&table, 0, &params[0])?;
    let ys = numeric_axis(&table, 1, &params[1])?;
    render_map(&table, &xs, &ys, &mut labels)
}

/// The texts around the plot.
struct Labels<'a> {
    title: &'a str,
    /// Parts of the note line, joined with "; ".
    note: Vec<String>,
    params: &'a [String],
    metric: &'a str,
}

/// One row of the table, reduced to what the plot needs.
struct Row {
    /// Index into [`Table::cycles`].
    cycle: usize,
    /// The cells of the plotted parameters.
    params: Vec<String>,
    /// The metric, for an ok row with a finite value.
    value: Option<f64>,
}

/// The rows of a sweep table.
struct Table {
    /// Cycle names, in order of first appearance.
    cycles: Vec<String>,
    rows: Vec<Row>,
    /// Rows whose status is not `ok`.
    failed: usize,
    /// Ok rows without a finite metric value.
    no_value: usize,
}

impl Table {
    fn read(csv: &mut dyn Read, params: &[String], metric: &str) -> Result<Table, PlotError> {
        let mut rd = csv::ReaderBuilder::new().has_headers(true).from_reader(csv);
        let cols = Columns::locate(rd.headers()?, params, metric)?;
        let mut table = Table {
            cycles: Vec::new(),
            rows: Vec::new(),
            failed: 0,
            no_value: 0,
        };
        for record in rd.records() {
            let record = record?;
            let cell = |i: usize| record.get(i).unwrap_or("");
            let ok = cell(cols.status) == "ok";
            let value = if ok {
                metric_value(&record, cols.metric, metric)?
            } else {
                None
            };
            table.failed += usize::from(!ok);
            table.no_value += usize::from(ok && value.is_none());
            table.rows.push(Row {
                cycle: intern(&mut table.cycles, cell(cols.cycle)),
                params: cols.params.iter().map(|&i| cell(i).to_string()).collect(),
                value,
            });
        }
        table.check(metric)?;
        Ok(table)
    }

    fn check(&self, metric: &str) -> Result<(), PlotError> {
        let ok = self.rows.len() - self.failed;
        if ok == 0 {
            return Err(PlotError::NoOkRow {
                rows: self.rows.len(),
            });
        }
        if self.rows.iter().all(|r| r.value.is_none()) {
            return Err(PlotError::NoValue {
                metric: metric.to_string(),
                ok,
            });
        }
        Ok(())
    }

    /// What was left out, for the note line.
    fn note(&self, metric: &str) -> Vec<String> {
        let mut note = Vec::new();
        if self.failed > 0 {
            note.push(format!(
                "{} of {} rows left out (status not ok)",
                self.failed,
                self.rows.len()
            ));
        }
        if self.no_value > 0 {
            note.push(format!(
                "{} ok rows without a value of {metric} left out",
                self.no_value
            ));
        }
        note
    }
}

/// The index of `name` in `names`, appended if it is new.
fn intern(names: &mut Vec<String>, name: &str) -> usize {
    match names.iter().position(|n| n == name) {
        Some(i) => i,
        None => {
            names.push(name.to_string());
            names.len() - 1
        }
    }
}

/// Where the columns a plot reads are in the table.
struct Columns {
    cycle: usize,
    status: usize,
    params: Vec<usize>,
    metric: usize,
}

impl Columns {
    fn locate(
        header: &csv::StringRecord,
        params: &[String],
        metric: &str,
    ) -> Result<Self, PlotError> {
        let position = |name: &str| header.iter().position(|h| h == name);
        let fixed = |name: &'static str| position(name).ok_or(PlotError::NotASweepTable(name));
        let find = |name: &str| {
            position(name).ok_or_else(|| PlotError::UnknownColumn {
                name: name.to_string(),
                suggestion: crate::devs::did_you_mean(name, header.iter()),
            })
        };
        Ok(Columns {
            cycle: fixed("cycle")?,
            status: fixed("status")?,
            params: params.iter().map(|p| find(p)).collect::<Result<_, _>>()?,
            metric: find(metric)?,
        })
    }
}

/// The metric of an ok row: `None` for an empty cell or a non-finite number.
fn metric_value(
    record: &csv::StringRecord,
    col: usize,
    metric: &str,
) -> Result<Option<f64>, PlotError> {
    let cell = record.get(col).unwrap_or("").trim();
    if cell.is_empty() {
        return Ok(None);
    }
    match cell.parse::<f64>() {
        Ok(v) => Ok(Some(v).filter(|v| v.is_finite())),
        Err(_) => Err(PlotError::NonNumericMetric {
            column: metric.to_string(),
            line: record.position().map_or(0, |p| p.line()),
            value: cell.to_string(),
        }),
    }
}

/// A parameter cell as a finite number: a number, or the RON of a newtype around one
/// (`EnergyWh(60000.0)`).
fn number(cell: &str) -> Option<f64> {
    let cell = cell.trim();
    let inner = match cell.strip_suffix(')').and_then(|c| c.split_once('(')) {
        Some((name, inner))
            if !name.is_empty() && name.chars().all(|c| c.is_alphanumeric() || c == '_') =>
        {
            inner
        }
        _ => cell,
    };
    // `+ 0.0` turns -0 into 0, so that equal positions have equal bits.
    let v = inner.trim().parse::<f64>().ok().filter(|v| v.is_finite())?;
    Some(v + 0.0)
}

/// The x positions of every row for parameter `k`.
enum Axis {
    /// Every cell is a number.
    Numeric(Vec<f64>),
    /// Some cell is not: the distinct cells in order of first appearance, and each row's index.
    Categorical(Vec<String>, Vec<usize>),
}

impl Axis {
    fn of(table: &Table, k: usize) -> Axis {
        let numbers: Option<Vec<f64>> = table.rows.iter().map(|r| number(&r.params[k])).collect();
        if let Some(xs) = numbers {
            return Axis::Numeric(xs);
        }
        let mut labels = Vec::new();
        let index = table
            .rows
            .iter()
            .map(|r| intern(&mut labels, &r.params[k]))
            .collect();
        Axis::Categorical(labels, index)
    }

    /// The position of row `i`.
    fn x(&self, i: usize) -> f64 {
        match self {
            Axis::Numeric(xs) => xs[i],
            Axis::Categorical(_, index) => index[i] as f64,
        }
    }
}

fn numeric_axis(table: &Table, k: usize, column: &str) -> Result<Vec<f64>, PlotError> {
    table
        .rows
        .iter()
        .map(|r| {
            number(&r.params[k]).ok_or_else(|| PlotError::NonNumericParameter {
                column: column.to_string(),
                value: r.params[k].clone(),
            })
        })
        .collect()
}

/// The smallest and largest of some finite values (`(0, 1)` for none).
fn extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if lo <= hi {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

/// A `[lo, hi]` range with 5 % margins, never degenerate.
fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let span = hi - lo;
    if span <= 1e-12 * hi.abs().max(lo.abs()).max(1.0) {
        let pad = (hi.abs() * 0.05).max(0.5);
        (lo - pad, hi + pad)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Fills the background, draws the title band and the note line; returns the area below.
fn frame<'a>(root: &Area<'a>, labels: &Labels) -> Result<Area<'a>, PlotError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (top, body) = root.split_vertically(TITLE_H + NOTE_H);
    let centre = top.dim_in_pixel().0 as i32 / 2;
    let title =
        TextStyle::from(("sans-serif", 24).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    top.draw(&Text::new(labels.title, (centre, 16), title))
        .map_err(draw_err)?;
    if !labels.note.is_empty() {
        let note = TextStyle::from(("sans-serif", 14).into_font())
            .color(&RGBColor(90, 90, 90))
            .pos(Pos::new(HPos::Center, VPos::Top));
        top.draw(&Text::new(
            labels.note.join("; "),
            (centre, TITLE_H as i32),
            note,
        ))
        .map_err(draw_err)?;
    }
    Ok(body)
}

/// One cycle's line: its points sorted by x, and the mean at each distinct x.
#[derive(Default)]
struct Line {
    points: Vec<(f64, f64)>,
    means: Vec<(f64, f64)>,
}

/// The line of each cycle, and whether some x of a cycle has several points.
fn cycle_lines(table: &Table, x: &Axis) -> (Vec<Line>, bool) {
    let mut lines: Vec<Line> = table.cycles.iter().map(|_| Line::default()).collect();
    for (i, r) in table.rows.iter().enumerate() {
        if let Some(v) = r.value {
            lines[r.cycle].points.push((x.x(i), v));
        }
    }
    let mut repeated = false;
    for line in &mut lines {
        line.points.sort_by(|a, b| a.0.total_cmp(&b.0));
        for group in line.points.chunk_by(|a, b| a.0 == b.0) {
            repeated |= group.len() > 1;
            let mean = group.iter().map(|p| p.1).sum::<f64>() / group.len() as f64;
            line.means.push((group[0].0, mean));
        }
    }
    (lines, repeated)
}

/// The one-parameter plot: the metric against the parameter, a line per cycle.
fn render_lines(table: &Table, x: &Axis, labels: &mut Labels) -> Result<String, PlotError> {
    let (lines, repeated) = cycle_lines(table, x);
    if repeated {
        labels
            .note
            .push("lines join the mean of the points at each x".into());
    }
    let (x0, x1) = match x {
        Axis::Numeric(xs) => padded(extent(xs.iter().copied())),
        Axis::Categorical(names, _) => (-0.5, names.len() as f64 - 0.5),
    };
    let (y0, y1) = padded(extent(table.rows.iter().filter_map(|r| r.value)));
    let category = |v: &f64| match x {
        Axis::Categorical(names, _) if (v - v.round()).abs() < 1e-6 && *v > -0.5 => {
            names.get(v.round() as usize).cloned().unwrap_or_default()
        }
        _ => String::new(),
    };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (WIDTH, TITLE_H + NOTE_H + CHART_H))
            .into_drawing_area();
        let body = frame(&root, labels)?;
        let (plot, legend) = body.split_horizontally(WIDTH - LEGEND_W);
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .margin_right(20)
            .x_label_area_size(50)
            .y_label_area_size(95)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_err)?;
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(labels.params[0].as_str())
            .y_desc(labels.metric)
            .label_style(("sans-serif", LABEL_PX))
            .axis_desc_style(("sans-serif", DESC_PX))
            .light_line_style(RGBColor(235, 235, 235));
        if let Axis::Categorical(names, _) = x {
            mesh.x_labels(names.len()).x_label_formatter(&category);
        }
        mesh.draw().map_err(draw_err)?;
        for (k, line) in lines.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    line.means.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(draw_err)?;
            chart
                .draw_series(
                    line.points
                        .iter()
                        .map(|&p| Circle::new(p, 4, color.filled())),
                )
                .map_err(draw_err)?;
        }
        draw_legend(&legend, &table.cycles)?;
        root.present().map_err(draw_err)?;
    }
    Ok(buf)
}

/// The legend column: a line and the name of each cycle, top down.
fn draw_legend(area: &Area, cycles: &[String]) -> Result<(), PlotError> {
    let font = TextStyle::from(("sans-serif", LABEL_PX).into_font())
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, name) in cycles.iter().enumerate() {
        let y = 24 + 24 * k as i32;
        let color = PALETTE[k % PALETTE.len()];
        area.draw(&PathElement::new(
            vec![(8, y), (36, y)],
            color.stroke_width(2),
        ))
        .map_err(draw_err)?;
        area.draw(&Circle::new((22, y), 4, color.filled()))
            .map_err(draw_err)?;
        area.draw(&Text::new(name.as_str(), (44, y), font.clone()))
            .map_err(draw_err)?;
    }
    Ok(())
}

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The distinct values of a coordinate (from [`number`]: finite, no -0), sorted.
fn distinct(values: &[f64]) -> Vec<f64> {
    let mut d = values.to_vec();
    d.sort_by(f64::total_cmp);
    d.dedup();
    d
}

/// Cell boundaries for sorted distinct values: half-way between neighbours, the outer ones
/// half a neighbour's spacing out (or 5 % of the value, at least 0.5, for a single value).
fn edges(v: &[f64]) -> Vec<f64> {
    if v.len() < 2 {
        let (lo, hi) = padded((v[0], v[0]));
        return vec![lo, hi];
    }
    let n = v.len();
    let mut e = Vec::with_capacity(n + 1);
    e.push(v[0] - (v[1] - v[0]) / 2.0);
    e.extend(v.windows(2).map(|w| (w[0] + w[1]) / 2.0));
    e.push(v[n - 1] + (v[n - 1] - v[n - 2]) / 2.0);
    e
}

/// The two parameters' values when every combination of them occurs.
struct Grid {
    xv: Vec<f64>,
    yv: Vec<f64>,
}

impl Grid {
    fn detect(xs: &[f64], ys: &[f64]) -> Option<Grid> {
        let (xv, yv) = (distinct(xs), distinct(ys));
        let pairs: HashSet<(u64, u64)> = xs
            .iter()
            .zip(ys)
            .map(|(x, y)| (x.to_bits(), y.to_bits()))
            .collect();
        (pairs.len() == xv.len() * yv.len()).then_some(Grid { xv, yv })
    }

    fn index(values: &[f64], v: f64) -> usize {
        values.partition_point(|w| w.total_cmp(&v).is_lt())
    }

    /// Per cycle, the mean metric of each cell (row-major from the lowest y) and the most
    /// points a cell holds.
    fn means(&self, table: &Table, xs: &[f64], ys: &[f64]) -> (Vec<Vec<Option<f64>>>, usize) {
        let nx = self.xv.len();
        let cells = nx * self.yv.len();
        let mut sums = vec![vec![(0.0, 0usize); cells]; table.cycles.len()];
        for (i, r) in table.rows.iter().enumerate() {
            if let Some(v) = r.value {
                let c = Grid::index(&self.yv, ys[i]) * nx + Grid::index(&self.xv, xs[i]);
                let s = &mut sums[r.cycle][c];
                *s = (s.0 + v, s.1 + 1);
            }
        }
        let most = sums.iter().flatten().map(|s| s.1).max().unwrap_or(0);
        let means = sums
            .into_iter()
            .map(|cs| {
                cs.into_iter()
                    .map(|(s, n)| (n > 0).then(|| s / n as f64))
                    .collect()
            })
            .collect();
        (means, most)
    }
}

/// The viridis colour map (matplotlib's), sampled at nine evenly spaced points.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 45, 123),
    (59, 82, 139),
    (44, 114, 142),
    (33, 145, 140),
    (40, 174, 128),
    (94, 201, 98),
    (173, 220, 48),
    (253, 231, 37),
];

/// The colour of `v` on the viridis scale from `lo` to `hi` (clamped), interpolated linearly.
fn colour(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let k = (t.floor() as usize).min(VIRIDIS.len() - 2);
    let f = t - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The two-parameter plot: a heat map or a scatter per cycle, and a colour bar.
fn render_map(
    table: &Table,
    xs: &[f64],
    ys: &[f64],
    labels: &mut Labels,
) -> Result<String, PlotError> {
    let grid = Grid::detect(xs, ys);
    let means = grid.as_ref().map(|g| {
        let (means, most) = g.means(table, xs, ys);
        if means.iter().flatten().any(Option::is_none) {
            labels.note.push("grey cells: no ok point".into());
        }
        if most > 1 {
            labels.note.push("each cell: the mean of its points".into());
        }
        means
    });
    let ranges = match &grid {
        Some(g) => (outer(&edges(&g.xv)), outer(&edges(&g.yv))),
        None => (
            padded(extent(xs.iter().copied())),
            padded(extent(ys.iter().copied())),
        ),
    };
    let (lo, hi) = extent(table.rows.iter().filter_map(|r| r.value));
    let scale = if hi > lo { (lo, hi) } else { padded((lo, hi)) };
    let n = table.cycles.len().max(1);
    let cols = n.min(PANEL_COLS);
    let rows = n.div_ceil(cols);
    let size = (
        cols as u32 * PANEL_W + BAR_W,
        TITLE_H + NOTE_H + rows as u32 * PANEL_H,
    );
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        let body = frame(&root, labels)?;
        let (panels, bar) = body.split_horizontally(cols as u32 * PANEL_W);
        for (c, area) in panels.split_evenly((rows, cols)).iter().enumerate().take(n) {
            let mut chart = panel(area, &table.cycles[c], ranges, labels)?;
            match (&grid, &means) {
                (Some(g), Some(m)) => draw_cells(&mut chart, g, &m[c], scale)?,
                _ => draw_points(&mut chart, table, c, xs, ys, scale)?,
            }
        }
        colour_bar(&bar.split_vertically(PANEL_H).0, scale, labels.metric)?;
        root.present().map_err(draw_err)?;
    }
    Ok(buf)
}

fn outer(edges: &[f64]) -> (f64, f64) {
    (edges[0], edges[edges.len() - 1])
}

/// One cycle's panel with its axes, ready for cells or points.
fn panel<'a, 'b>(
    area: &'a Area<'b>,
    cycle: &str,
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
    labels: &Labels,
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = ChartBuilder::on(area)
        .caption(cycle, ("sans-serif", 18).into_font())
        .margin(8)
        .margin_right(20)
        .x_label_area_size(50)
        .y_label_area_size(95)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(labels.params[0].as_str())
        .y_desc(labels.params[1].as_str())
        .x_labels(6)
        .y_labels(6)
        .label_style(("sans-serif", LABEL_PX))
        .axis_desc_style(("sans-serif", DESC_PX))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(draw_err)?;
    Ok(chart)
}

/// A heat map: one rectangle per cell of the grid, coloured by its mean.
fn draw_cells(
    chart: &mut Chart,
    grid: &Grid,
    means: &[Option<f64>],
    scale: (f64, f64),
) -> Result<(), PlotError> {
    let (xe, ye) = (edges(&grid.xv), edges(&grid.yv));
    let nx = grid.xv.len();
    let cells = means.iter().enumerate().map(|(c, m)| {
        let (i, j) = (c % nx, c / nx);
        let fill = m.map_or(NO_DATA, |v| colour(v, scale));
        Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], fill.filled())
    });
    chart.draw_series(cells).map_err(draw_err)?;
    Ok(())
}

/// A scatter of cycle `c`'s points, coloured by the metric and outlined.
fn draw_points(
    chart: &mut Chart,
    table: &Table,
    c: usize,
    xs: &[f64],
    ys: &[f64],
    scale: (f64, f64),
) -> Result<(), PlotError> {
    let points: Vec<(f64, f64, f64)> = table
        .rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.cycle == c)
        .filter_map(|(i, r)| r.value.map(|v| (xs[i], ys[i], v)))
        .collect();
    let outline = RGBColor(60, 60, 60).stroke_width(1);
    chart
        .draw_series(
            points
                .iter()
                .map(|&(x, y, v)| Circle::new((x, y), 6, colour(v, scale).filled())),
        )
        .map_err(draw_err)?;
    chart
        .draw_series(
            points
                .iter()
                .map(|&(x, y, _)| Circle::new((x, y), 6, outline)),
        )
        .map_err(draw_err)?;
    Ok(())
}

/// Steps of the colour bar.
const BAR_STEPS: usize = 64;

/// The colour bar: the scale from `lo` (bottom) to `hi`, with the metric's ticks.
fn colour_bar(area: &Area, scale: (f64, f64), metric: &str) -> Result<(), PlotError> {
    let (lo, hi) = scale;
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(58)
        .margin_right(40)
        .y_label_area_size(100)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(8)
        .y_desc(metric)
        .label_style(("sans-serif", LABEL_PX))
        .axis_desc_style(("sans-serif", DESC_PX))
        .draw()
        .map_err(draw_err)?;
    let step = (hi - lo) / BAR_STEPS as f64;
    let bands = (0..BAR_STEPS).map(|k| {
        let a = lo + step * k as f64;
        Rectangle::new(
            [(0.0, a), (1.0, a + step)],
            colour(a + step / 2.0, scale).filled(),
        )
    });
    chart.draw_series(bands).map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const CYCLES: [&str; 3] = ["hwfet", "udds", "us06"];

    /// A made-up metric of mass [kg] and capacity [Wh] on cycle `c`.
    fn wh_per_km(mass: f64, capacity: f64, c: usize) -> f64 {
        100.0 + 0.05 * mass + capacity / 2000.0 + 20.0 * c as f64
    }

    /// A sweep table over `points` (mass [kg], capacity [Wh]) on `cycles` cycles; the point
    /// `failed` (if any) fails on every cycle.
    fn table(points: &[(f64, f64)], cycles: usize, failed: Option<usize>) -> String {
        let mut csv = String::from(
            "point,cycle,wheels.road_load.mass_kg,battery.capacity,status,battery_wh_per_km,fuel_l\n",
        );
        for (p, &(m, cap)) in points.iter().enumerate() {
            for (c, cycle) in CYCLES.iter().enumerate().take(cycles) {
                let (status, wh) = if failed == Some(p) {
                    (
                        "\"battery: soc out of range, 1.2 > 1\"".to_string(),
                        String::new(),
                    )
                } else {
                    ("ok".to_string(), format!("{}", wh_per_km(m, cap, c)))
                };
                csv += &format!("{p},{cycle},{m},EnergyWh({cap:?}),{status},{wh},\n");
            }
        }
        csv
    }

    fn grid(nx: usize, ny: usize) -> Vec<(f64, f64)> {
        (0..nx)
            .flat_map(|i| {
                (0..ny).map(move |j| (1200.0 + 100.0 * i as f64, 40_000.0 + 5000.0 * j as f64))
            })
            .collect()
    }

    /// A Latin hypercube of `n` points: each axis's strata in a different order.
    fn lhs(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let j = (i * 7 + 3) % n;
                (
                    1200.0 + 50.0 * i as f64 + 13.0,
                    40_000.0 + 2500.0 * j as f64 + 700.0,
                )
            })
            .collect()
    }

    fn render(csv: &str, params: &[&str], metric: &str) -> Result<String, PlotError> {
        let params: Vec<String> = params.iter().map(|p| p.to_string()).collect();
        render_sweep_svg(&mut csv.as_bytes(), &params, metric, "bev sweep")
    }

    const MASS: &str = "wheels.road_load.mass_kg";
    const CAP: &str = "battery.capacity";
    const WH: &str = "battery_wh_per_km";

    fn hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    /// The `points` of every polyline stroked with colour `c`.
    fn polylines(svg: &str, c: RGBColor) -> Vec<Vec<(f64, f64)>> {
        let stroke = format!("stroke=\"{}\"", hex(c));
        svg.split("<polyline")
            .skip(1)
            .filter(|e| e.split("/>").next().unwrap().contains(&stroke))
            .map(|e| {
                let pts = e
                    .split("points=\"")
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap();
                pts.split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect()
            })
            .collect()
    }

    fn count(svg: &str, needle: &str) -> usize {
        svg.matches(needle).count()
    }

    #[test]
    fn one_parameter_draws_a_sorted_line_per_cycle() {
        // Points in descending mass: the lines must still run left to right.
        let mut points = grid(6, 1);
        points.reverse();
        let svg = render(&table(&points, 3, Some(2)), &[MASS], WH).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("bev sweep"));
        assert!(svg.contains(MASS) && svg.contains(WH));
        assert!(svg.contains("3 of 18 rows left out (status not ok)"));
        for (k, cycle) in CYCLES.iter().enumerate() {
            assert!(
                svg.contains(&format!(">\n{cycle}\n</text>")),
                "legend names {cycle}"
            );
            let lines = polylines(&svg, PALETTE[k]);
            // The cycle's line (5 ok points) and its legend sample.
            assert_eq!(lines.len(), 2, "{cycle}");
            let line = lines.iter().find(|l| l.len() == 5).expect("a 5-point line");
            assert!(
                line.windows(2).all(|w| w[0].0 < w[1].0),
                "sorted by x: {line:?}"
            );
            let filled = format!("fill=\"{}\"", hex(PALETTE[k]));
            assert_eq!(
                count(&svg, &filled),
                5 + 1,
                "{cycle}: a marker per ok point"
            );
        }
        assert!(polylines(&svg, PALETTE[3]).is_empty(), "no fourth series");
    }

    #[test]
    fn repeated_x_joins_means_and_text_parameters_are_categories() {
        let svg = render(&table(&grid(4, 3), 1, None), &[MASS], WH).unwrap();
        assert!(svg.contains("lines join the mean of the points at each x"));
        let line = polylines(&svg, PALETTE[0]);
        assert!(
            line.iter().any(|l| l.len() == 4),
            "one mean per x: {line:?}"
        );
        assert_eq!(
            count(&svg, &format!("fill=\"{}\"", hex(PALETTE[0]))),
            12 + 1
        );

        let text = table(&grid(1, 3), 2, None).replace("EnergyWh(", "Pack(wh: ");
        let svg = render(&text, &[CAP], WH).unwrap();
        let at = |label: &str| svg.find(&format!(">\n{label}\n</text>")).unwrap();
        assert!(at("Pack(wh: 40000.0)") < at("Pack(wh: 45000.0)"));
        assert!(at("Pack(wh: 45000.0)") < at("Pack(wh: 50000.0)"));
    }

    #[test]
    fn a_grid_is_a_heat_map_per_cycle_on_one_scale() {
        let (nx, ny) = (6, 4);
        let svg = render(&table(&grid(nx, ny), 3, Some(5)), &[MASS, CAP], WH).unwrap();
        for cycle in CYCLES {
            assert!(
                svg.contains(&format!(">\n{cycle}\n</text>")),
                "a panel for {cycle}"
            );
        }
        assert!(svg.contains("3 of 72 rows left out (status not ok)"));
        assert!(svg.contains("grey cells: no ok point"));
        assert_eq!(
            count(&svg, &format!("fill=\"{}\"", hex(NO_DATA))),
            3,
            "the failed cell"
        );
        assert!(count(&svg, "<rect") >= nx * ny * 3 + BAR_STEPS);
        // One shared scale: the lowest metric (hwfet, lightest, smallest) and the highest
        // (us06, heaviest, largest) take the ends of the colour map, once each.
        let (first, last) = (VIRIDIS[0], VIRIDIS[VIRIDIS.len() - 1]);
        for end in [first, last] {
            let fill = format!("fill=\"{}\"", hex(RGBColor(end.0, end.1, end.2)));
            assert_eq!(count(&svg, &fill), 1, "{fill}");
        }
        assert!(!svg.contains("each cell: the mean"));
        let three = table(&grid(3, 2).repeat(2), 1, None);
        let svg = render(&three, &[MASS, CAP], WH).unwrap();
        assert!(svg.contains("each cell: the mean of its points"));
    }

    #[test]
    fn scattered_points_are_a_scatter_coloured_by_the_metric() {
        let svg = render(&table(&lhs(40), 2, Some(5)), &[MASS, CAP], WH).unwrap();
        assert!(svg.contains("2 of 80 rows left out (status not ok)"));
        assert!(!svg.contains("grey cells"));
        // A filled disc and its outline per ok point; no heat-map cells.
        assert_eq!(count(&svg, "<circle"), 2 * 78);
        assert!(count(&svg, "<rect") < BAR_STEPS + 8);
        assert!(svg.contains(">\nhwfet\n</text>") && svg.contains(">\nudds\n</text>"));
    }

    #[test]
    fn the_colour_scale_runs_through_viridis() {
        let c = |v| colour(v, (10.0, 20.0));
        let rgb = |t: (u8, u8, u8)| RGBColor(t.0, t.1, t.2);
        assert_eq!(c(10.0), rgb(VIRIDIS[0]));
        assert_eq!(c(15.0), rgb(VIRIDIS[4]));
        assert_eq!(c(20.0), rgb(VIRIDIS[8]));
        assert_eq!(c(-1e9), c(10.0));
        assert_eq!(c(1e9), c(20.0));
        assert_ne!(c(10.5), c(10.0));
    }

    #[test]
    fn parameter_cells_are_numbers_or_one_number_newtypes() {
        assert_eq!(number("1200.5"), Some(1200.5));
        assert_eq!(number(" EnergyWh(60000.0) "), Some(60000.0));
        assert_eq!(number("-0").map(f64::to_bits), Some(0.0f64.to_bits()));
        for text in [
            "Pack(wh: 1.0)",
            "Thermostat",
            "inf",
            "NaN",
            "(1.0)",
            "a b(1)",
            "",
        ] {
            assert_eq!(number(text), None, "{text:?}");
        }
        let xs = [1.0, 1.0, 2.0, 2.0];
        assert!(Grid::detect(&xs, &[5.0, 6.0, 5.0, 6.0]).is_some());
        assert!(Grid::detect(&xs, &[5.0, 6.0, 6.0, 7.0]).is_none());
        assert_eq!(edges(&[1.0, 2.0, 4.0]), vec![0.5, 1.5, 3.0, 5.0]);
    }

    #[test]
    fn errors_are_typed() {
        let csv = table(&grid(2, 2), 2, Some(1));
        let e = |params: &[&str], metric: &str| render(&csv, params, metric).unwrap_err();
        assert!(matches!(e(&[], WH), PlotError::ParamCount(0)));
        assert!(matches!(
            e(&[MASS, CAP, MASS], WH),
            PlotError::ParamCount(3)
        ));
        let err = e(&["wheels.road_load.mass"], WH);
        assert!(
            matches!(&err, PlotError::UnknownColumn { name, suggestion: Some(s) }
                if name == "wheels.road_load.mass" && s == MASS),
            "{err}"
        );
        assert!(matches!(
            e(&[MASS], "nope"),
            PlotError::UnknownColumn { .. }
        ));
        let text = csv.replace("EnergyWh(", "Pack(wh: ");
        let err = render(&text, &[MASS, CAP], WH).unwrap_err();
        assert!(
            matches!(&err, PlotError::NonNumericParameter { column, value }
                if column == CAP && value == "Pack(wh: 40000.0)"),
            "{err}"
        );
        let err = render(&csv, &[MASS], "status").unwrap_err();
        assert!(
            matches!(&err, PlotError::NonNumericMetric { line: 2, value, .. } if value == "ok"),
            "{err}"
        );
        let failed = table(&grid(2, 1), 1, Some(0)).replace(",ok,", ",bad,");
        let err = render(&failed, &[MASS], WH).unwrap_err();
        assert!(matches!(err, PlotError::NoOkRow { rows: 2 }), "{err}");
        let err = render(&csv, &[MASS], "fuel_l").unwrap_err();
        assert!(matches!(err, PlotError::NoValue { ok: 6, .. }), "{err}");
        let no_status = "point,cycle,m,x\n0,udds,1,2\n";
        let err = render(no_status, &["m"], "x").unwrap_err();
        assert!(matches!(err, PlotError::NotASweepTable("status")), "{err}");
        let ragged = "point,cycle,m,status,x\n0,udds,1,ok\n";
        assert!(matches!(
            render(ragged, &["m"], "x"),
            Err(PlotError::Csv(_))
        ));
    }
}
