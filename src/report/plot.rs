//! The run plot: one SVG of stacked panels sharing the time axis.
//!
//! Panels, top to bottom, each only when it has data: speed vs target \[m/s\], SOC \[-\],
//! power by source \[kW\] (given in W), cumulative fuel \[L\]. Rendered with plotters'
//! `SVGBackend` into a string (its built-in font layer needs no system fonts: text becomes SVG
//! `<text>` elements), then written atomically with [`write_atomic`](super::write_atomic).
//!
//! Non-finite samples are skipped. Long series are thinned for drawing to at most about
//! [`MAX_POINTS`] points per line with min/max bucketing, which keeps peaks visible and the
//! SVG small.

use std::path::Path;

use plotters::prelude::*;

use super::{write_string_atomic, ReportError, Series};

/// Largest number of points drawn per line (after min/max thinning).
pub const MAX_POINTS: usize = 4000;

/// Width of the SVG \[px\].
const WIDTH: u32 = 1000;
/// Height of the title band \[px\].
const TITLE_H: u32 = 80;
/// Height of one panel \[px\] (four panels: 900 px in all).
const PANEL_H: u32 = 205;

/// Line colours, in order (also the sweep plot's).
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// What to plot. Every present series must have one value per entry of `time_s`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlotSpec {
    /// Title above the panels.
    pub title: String,
    /// Sample times \[s\].
    pub time_s: Vec<f64>,
    /// Vehicle speed \[m/s\].
    pub speed_mps: Option<Vec<f64>>,
    /// Target (cycle) speed \[m/s\].
    pub target_mps: Option<Vec<f64>>,
    /// Battery state of charge \[-\].
    pub soc: Option<Vec<f64>>,
    /// Power by source, named \[W\] (plotted in kW).
    pub powers_w: Vec<(String, Vec<f64>)>,
    /// Cumulative fuel used \[L\].
    pub fuel_l: Option<Vec<f64>>,
}

impl PlotSpec {
    /// Whether [`PlotSpec::from_series`] reads the column called `name` (besides the first
    /// column, time): a series kept only to be plotted needs no other.
    pub fn uses_column(name: &str) -> bool {
        matches!(name, "speed_mps" | "target_mps" | "soc" | "fuel_l") || name.ends_with("_power_w")
    }

    /// A spec from a recorded [`Series`] by its column-name convention: time from the first
    /// column, `speed_mps`, `target_mps`, `soc`, `fuel_l`, and every column ending in
    /// `_power_w` as a power trace named by the prefix (`battery_power_w` → `battery`).
    /// Missing columns leave their panel out.
    pub fn from_series(title: impl Into<String>, series: &Series) -> Self {
        PlotSpec {
            title: title.into(),
            time_s: series.time(),
            speed_mps: series.column("speed_mps"),
            target_mps: series.column("target_mps"),
            soc: series.column("soc"),
            powers_w: series
                .columns
                .iter()
                .enumerate()
                .filter_map(|(i, c)| {
                    c.strip_suffix("_power_w")
                        .map(|name| (name.to_string(), series.column_iter(i).collect()))
                })
                .collect(),
            fuel_l: series.column("fuel_l"),
        }
    }
}

/// Panel titles, as they appear in the SVG.
pub const PANEL_SPEED: &str = "Speed vs target";
/// See [`PANEL_SPEED`].
pub const PANEL_SOC: &str = "Battery state of charge";
/// See [`PANEL_SPEED`].
pub const PANEL_POWER: &str = "Power by source";
/// See [`PANEL_SPEED`].
pub const PANEL_FUEL: &str = "Fuel used";

struct Line {
    name: String,
    color: RGBColor,
    width: u32,
    points: Vec<(f64, f64)>,
}

struct Panel {
    title: &'static str,
    y_desc: &'static str,
    lines: Vec<Line>,
}

/// Finite `(t, y · scale)` points of a series, thinned to about [`MAX_POINTS`].
fn points(time: &[f64], ys: &[f64], scale: f64) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = time
        .iter()
        .zip(ys)
        .map(|(&t, &y)| (t, y * scale))
        .filter(|(t, y)| t.is_finite() && y.is_finite())
        .collect();
    thin(pts, MAX_POINTS)
}

/// Min/max bucketing: splits the points into `max / 2` buckets and keeps, per bucket, its
/// smallest and largest value in time order; the last point is always kept.
fn thin(pts: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if pts.len() <= max || max < 4 {
        return pts;
    }
    let buckets = max / 2 - 1;
    let size = pts.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(max);
    for chunk in pts.chunks(size) {
        let (mut lo, mut hi) = (0, 0);
        for (k, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = k;
            }
            if p.1 > chunk[hi].1 {
                hi = k;
            }
        }
        let (a, b) = (lo.min(hi), lo.max(hi));
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    if let Some(&last) = pts.last() {
        if out.last() != Some(&last) {
            out.push(last);
        }
    }
    out
}

/// A `[lo, hi]` range with 5 % margins, never degenerate.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= 1e-12 * hi.abs().max(lo.abs()).max(1.0) {
        let pad = (hi.abs() * 0.05).max(0.5);
        (lo - pad, hi + pad)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

fn check_len(name: &str, ys: &[f64], n: usize) -> Result<(), String> {
    if ys.len() == n {
        Ok(())
    } else {
        Err(format!(
            "series {name:?} has {} values but time_s has {n}",
            ys.len()
        ))
    }
}

/// Validates the spec and turns it into the panels that have data.
fn panels(spec: &PlotSpec) -> Result<Vec<Panel>, String> {
    let t = &spec.time_s;
    let n = t.len();
    let mut out = Vec::new();
    let line = |name: &str, color: usize, ys: &[f64], scale: f64| -> Result<_, String> {
        check_len(name, ys, n)?;
        Ok(Line {
            name: name.to_string(),
            color: PALETTE[color % PALETTE.len()],
            width: 2,
            points: points(t, ys, scale),
        })
    };
    let mut speed = Vec::new();
    if let Some(ys) = &spec.target_mps {
        let mut l = line("target", 0, ys, 1.0)?;
        l.color = RGBColor(150, 150, 150);
        l.width = 4;
        speed.push(l);
    }
    if let Some(ys) = &spec.speed_mps {
        speed.push(line("speed", 0, ys, 1.0)?);
    }
    out.push(Panel {
        title: PANEL_SPEED,
        y_desc: "speed [m/s]",
        lines: speed,
    });
    let mut soc = Vec::new();
    if let Some(ys) = &spec.soc {
        soc.push(line("SOC", 2, ys, 1.0)?);
    }
    out.push(Panel {
        title: PANEL_SOC,
        y_desc: "SOC [-]",
        lines: soc,
    });
    let mut power = Vec::new();
    for (k, (name, ys)) in spec.powers_w.iter().enumerate() {
        power.push(line(name, k, ys, 1e-3)?);
    }
    out.push(Panel {
        title: PANEL_POWER,
        y_desc: "power [kW]",
        lines: power,
    });
    let mut fuel = Vec::new();
    if let Some(ys) = &spec.fuel_l {
        fuel.push(line("fuel", 3, ys, 1.0)?);
    }
    out.push(Panel {
        title: PANEL_FUEL,
        y_desc: "fuel [L]",
        lines: fuel,
    });
    out.retain(|p| p.lines.iter().any(|l| !l.points.is_empty()));
    Ok(out)
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn draw(spec: &PlotSpec, panels: &[Panel], buf: &mut String) -> Result<(), String> {
    let height = TITLE_H + PANEL_H * panels.len().max(1) as u32;
    let root = SVGBackend::with_string(buf, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let body = root
        .titled(&spec.title, ("sans-serif", 26).into_font())
        .map_err(err)?;
    if panels.is_empty() {
        body.draw(&Text::new(
            "no data",
            (WIDTH as i32 / 2 - 40, PANEL_H as i32 / 2),
            ("sans-serif", 20).into_font(),
        ))
        .map_err(err)?;
        root.present().map_err(err)?;
        return Ok(());
    }
    let (t0, t1) = spec
        .time_s
        .iter()
        .filter(|t| t.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    let (t0, t1) = if t1 > t0 { (t0, t1) } else { (t0, t0 + 1.0) };
    for (area, panel) in body.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let (lo, hi) = panel
            .lines
            .iter()
            .flat_map(|l| l.points.iter())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let (lo, hi) = padded(lo, hi);
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 18).into_font())
            .margin(8)
            .margin_right(24)
            .x_label_area_size(38)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(panel.y_desc)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for l in &panel.lines {
            let style = l.color.stroke_width(l.width);
            chart
                .draw_series(LineSeries::new(l.points.iter().copied(), style))
                .map_err(err)?
                .label(l.name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        if panel.lines.len() > 1 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13).into_font())
                .draw()
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Renders the plot to an SVG document in memory.
pub fn render_svg_string(spec: &PlotSpec) -> Result<String, ReportError> {
    render(spec).map_err(|msg| ReportError::Plot { path: None, msg })
}

fn render(spec: &PlotSpec) -> Result<String, String> {
    let panels = panels(spec)?;
    let mut buf = String::new();
    draw(spec, &panels, &mut buf)?;
    Ok(buf)
}

/// Renders the plot and writes it to `path` atomically. Errors name `path`.
pub fn render_svg(spec: &PlotSpec, path: impl AsRef<Path>) -> Result<(), ReportError> {
    let path = path.as_ref();
    let svg = render(spec).map_err(|msg| ReportError::Plot {
        path: Some(path.to_path_buf()),
        msg,
    })?;
    write_string_atomic(path, &svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(n: usize) -> PlotSpec {
        let time_s: Vec<f64> = (0..n).map(|i| i as f64 * 0.5).collect();
        let target: Vec<f64> = time_s
            .iter()
            .map(|t| (t / 10.0).sin().abs() * 20.0)
            .collect();
        let speed: Vec<f64> = target.iter().map(|v| v * 0.98).collect();
        PlotSpec {
            title: "bev_sedan on udds".into(),
            soc: Some(time_s.iter().map(|t| 0.9 - t * 1e-4).collect()),
            powers_w: vec![
                ("battery".into(), speed.iter().map(|v| v * 1500.0).collect()),
                ("engine".into(), vec![0.0; n]),
            ],
            fuel_l: Some(time_s.iter().map(|t| t * 1e-3).collect()),
            speed_mps: Some(speed),
            target_mps: Some(target),
            time_s,
        }
    }

    #[test]
    fn svg_file_has_all_panels() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.svg");
        render_svg(&spec(600), &p).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.len() > 1000);
        assert!(svg.contains("<svg"));
        for title in [
            PANEL_SPEED,
            PANEL_SOC,
            PANEL_POWER,
            PANEL_FUEL,
            "bev_sedan on udds",
            "time [s]",
            "speed [m/s]",
            "SOC [-]",
            "power [kW]",
            "fuel [L]",
            "battery",
            "engine",
        ] {
            assert!(svg.contains(title), "missing {title:?}");
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn panels_without_data_are_omitted() {
        let mut s = spec(50);
        s.soc = None;
        s.fuel_l = None;
        s.powers_w.clear();
        s.target_mps = None;
        let svg = render_svg_string(&s).unwrap();
        assert!(svg.contains(PANEL_SPEED));
        assert!(!svg.contains(PANEL_SOC) && !svg.contains(PANEL_POWER));
        assert!(!svg.contains(PANEL_FUEL));
        assert!(svg.contains("height=\"285\""), "one panel: 80 + 205 px");

        let empty = render_svg_string(&PlotSpec {
            title: "nothing".into(),
            ..PlotSpec::default()
        })
        .unwrap();
        assert!(empty.contains("<svg") && empty.contains("no data"));

        // Constant and partly non-finite data still render.
        let mut c = spec(10);
        c.soc = Some(vec![0.5; 10]);
        c.fuel_l.as_mut().unwrap()[3] = f64::NAN;
        assert!(render_svg_string(&c).unwrap().contains(PANEL_FUEL));
    }

    #[test]
    fn spec_from_series_follows_the_column_convention() {
        let mut s = Series::new([
            "time_s",
            "speed_mps",
            "soc",
            "battery_power_w",
            "engine_power_w",
        ]);
        s.push_row(&[0.0, 1.0, 0.9, 10.0, 0.0]).unwrap();
        s.push_row(&[1.0, 2.0, 0.8, 20.0, 5.0]).unwrap();
        let p = PlotSpec::from_series("t", &s);
        assert_eq!(p.time_s, vec![0.0, 1.0]);
        assert_eq!(p.speed_mps, Some(vec![1.0, 2.0]));
        assert_eq!(p.target_mps, None);
        assert_eq!(p.fuel_l, None);
        assert_eq!(p.powers_w[0], ("battery".to_string(), vec![10.0, 20.0]));
        assert_eq!(p.powers_w[1].0, "engine");
        let svg = render_svg_string(&p).unwrap();
        assert!(svg.contains(PANEL_POWER) && !svg.contains(PANEL_FUEL));
    }

    #[test]
    fn mismatched_lengths_are_an_error_naming_the_file_and_series() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.svg");
        let mut s = spec(20);
        s.soc = Some(vec![0.5; 19]);
        let e = render_svg(&s, &p).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("bad.svg") && msg.contains("SOC"), "{msg}");
        assert!(!p.exists());
    }

    #[test]
    fn long_series_are_thinned_keeping_extremes() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (i as f64, if i == 54_321 { 99.0 } else { (i % 7) as f64 }))
            .collect();
        let th = thin(pts, MAX_POINTS);
        assert!(th.len() <= MAX_POINTS, "{}", th.len());
        assert!(th.iter().any(|p| p.1 == 99.0));
        assert_eq!(th.last().unwrap().0, 99_999.0);
        assert!(th.windows(2).all(|w| w[0].0 < w[1].0));
        let svg = render_svg_string(&spec(50_000)).unwrap();
        assert!(svg.len() < 2_000_000, "{}", svg.len());
    }
}
