//! Regenerates the paper's studies (Tables 2–3, Figures 2–5) as SVG plots, and prints the
//! tables to stdout. See `docs/PAPER.md` for what each one reproduces and how.
//!
//! ```text
//! cargo run --release --example paper -- OUTDIR
//! ```
//!
//! Writes `OUTDIR/paper_table3.svg`, `paper_fig2.svg`, `paper_fig3.svg`, `paper_fig4.svg` and
//! `paper_fig5.svg` (OUTDIR is created).

mod studies;

use std::path::Path;

use anyhow::{bail, Context, Result};
use plotters::prelude::*;

use studies::*;

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(0, 0, 0),
];

#[derive(Clone, Copy, PartialEq)]
enum Style {
    Solid,
    Dashed,
    Markers,
}

struct Line {
    name: String,
    pts: Vec<(f64, f64)>,
    color: usize,
    style: Style,
}

fn line(name: impl Into<String>, pts: Vec<(f64, f64)>, color: usize, style: Style) -> Line {
    Line {
        name: name.into(),
        pts,
        color,
        style,
    }
}

struct Panel {
    caption: String,
    x_label: String,
    y_label: String,
    lines: Vec<Line>,
}

fn panel(caption: &str, x: &str, y: &str, lines: Vec<Line>) -> Panel {
    Panel {
        caption: caption.into(),
        x_label: x.into(),
        y_label: y.into(),
        lines,
    }
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

/// Renders panels in a grid of `cols` columns into one SVG file.
fn render(path: &Path, title: &str, panels: &[Panel], cols: usize) -> Result<()> {
    let rows = panels.len().div_ceil(cols);
    let (w, h) = (520 * cols as u32, 60 + 340 * rows as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 22))?;
        let areas = root.split_evenly((rows, cols));
        for (p, area) in panels.iter().zip(areas.iter()) {
            let (x0, x1) = range(p.lines.iter().flat_map(|l| l.pts.iter().map(|q| q.0)));
            let (y0, y1) = range(p.lines.iter().flat_map(|l| l.pts.iter().map(|q| q.1)));
            let mut chart = ChartBuilder::on(area)
                .caption(&p.caption, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc(p.x_label.as_str())
                .y_desc(p.y_label.as_str())
                .light_line_style(WHITE)
                .label_style(("sans-serif", 12))
                .draw()?;
            for l in &p.lines {
                let c = PALETTE[l.color % PALETTE.len()];
                let style = ShapeStyle::from(&c).stroke_width(2);
                let legend = |s: ShapeStyle| {
                    move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 18, y)], s)
                };
                match l.style {
                    Style::Solid => chart
                        .draw_series(LineSeries::new(l.pts.iter().copied(), style))?
                        .label(l.name.as_str())
                        .legend(legend(style)),
                    Style::Dashed => chart
                        .draw_series(DashedLineSeries::new(l.pts.iter().copied(), 6, 4, style))?
                        .label(l.name.as_str())
                        .legend(legend(style)),
                    Style::Markers => chart
                        .draw_series(
                            l.pts
                                .iter()
                                .map(|&q| Circle::new(q, 3, ShapeStyle::from(&c).filled())),
                        )?
                        .label(l.name.as_str())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, c.filled())),
                };
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        root.present()?;
    }
    std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

fn print_table2() {
    println!(
        "Table 2 reproduced (E_max = {} kJ, dSOC/dt = -P_total/E_max, Euler, 1 s):",
        TABLE2_E_MAX_J / 1e3
    );
    println!(" k  t   P_fuel  P_ICE   P_EM  P_total   SOC     SOC(2dp) paper");
    let rows = table2(TABLE2_E_MAX_J);
    for r in &rows {
        if r.k == 0 {
            println!(
                "{:2} {:2} {:>7} {:>6} {:>6} {:>7}   {:.4}  {:.2}     {:.2}",
                r.k,
                r.t_s,
                "-",
                "-",
                "-",
                "-",
                r.soc,
                round2(r.soc),
                TABLE2_SOC[0]
            );
        } else {
            println!(
                "{:2} {:2} {:7.0} {:6.0} {:6.0} {:7.0}   {:.4}  {:.2}     {:.2}{}",
                r.k,
                r.t_s,
                r.p_fuel_w,
                r.p_ice_w,
                r.p_em_w,
                r.p_total_w,
                r.soc,
                round2(r.soc),
                TABLE2_SOC[r.k],
                if (round2(r.soc) - TABLE2_SOC[r.k]).abs() < 1e-9 {
                    ""
                } else {
                    "  ≠"
                }
            );
        }
    }
    let (a, b, c) = table2_rate_bounds();
    println!(
        "printed column implies mean drop ≤ {a:.4}/s (k 0→2), ≥ {b:.4}/s (k 2→5), ≤ {c:.4}/s (k 5→10)\n"
    );
}

fn table3_svg(out: &Path) -> Result<()> {
    let rows = table3();
    println!("Table 3 reproduced: dSOC/dt = P_total(t)/E_max, P_total = P0·exp(-λt), Δt = 0.1 s");
    let ode = Table3Ode::paper();
    println!(
        "  P0 = {:.1} W, λ = {:.5} 1/s, E_max = {:.1} kJ",
        ode.p0_w,
        ode.lambda_per_s,
        ode.e_max_j / 1e3
    );
    println!(" k   t    P_total[kW] paper  exact SOC    RK4 SOC      Euler SOC    |RK4-exact|  |Euler-exact|  paper RK4% Euler%");
    for r in &rows {
        let paper_p = if r.k == 0 {
            0.0
        } else {
            TABLE1_P_TOTAL_KW[r.k - 1]
        };
        println!(
            "{:2} {:.1}  {:8.3}  {:7.3}  {:.9}  {:.9}  {:.9}  {:.2e}     {:.2e}       {:5.1}  {:5.1}",
            r.k,
            r.t_s,
            r.p_total_w / 1e3,
            paper_p,
            r.exact,
            r.rk4,
            r.euler,
            (r.rk4 - r.exact).abs(),
            (r.euler - r.exact).abs(),
            TABLE3_RK4_PCT[r.k],
            TABLE3_EULER_PCT[r.k]
        );
    }
    println!();
    let pts =
        |f: &dyn Fn(&Table3Row) -> f64| rows.iter().map(|r| (r.t_s, f(r))).collect::<Vec<_>>();
    let fine: Vec<(f64, f64)> = (0..=100)
        .map(|i| (i as f64 * 0.01, 100.0 * ode.exact(i as f64 * 0.01)))
        .collect();
    let log_err = |f: &dyn Fn(&Table3Row) -> f64| {
        rows.iter()
            .skip(1)
            .map(|r| (r.t_s, (f(r) - r.exact).abs().max(1e-18).log10()))
            .collect::<Vec<_>>()
    };
    render(
        &out.join("paper_table3.svg"),
        "Table 3: SOC by RK4 and Euler (Δt = 0.1 s) against the exact solution",
        &[
            panel(
                "SOC [%]",
                "t [s]",
                "SOC [%]",
                vec![
                    line("exact", fine, 5, Style::Solid),
                    line("RK4", pts(&|r| 100.0 * r.rk4), 0, Style::Markers),
                    line("Euler", pts(&|r| 100.0 * r.euler), 1, Style::Dashed),
                    line(
                        "paper RK4",
                        TABLE3_RK4_PCT
                            .iter()
                            .enumerate()
                            .map(|(k, &v)| (k as f64 * 0.1, v))
                            .collect(),
                        2,
                        Style::Dashed,
                    ),
                    line(
                        "paper Euler",
                        TABLE3_EULER_PCT
                            .iter()
                            .enumerate()
                            .map(|(k, &v)| (k as f64 * 0.1, v))
                            .collect(),
                        3,
                        Style::Dashed,
                    ),
                ],
            ),
            panel(
                "error against the exact solution",
                "t [s]",
                "log10 |SOC − exact|",
                vec![
                    line("RK4", log_err(&|r| r.rk4), 0, Style::Solid),
                    line("Euler", log_err(&|r| r.euler), 1, Style::Solid),
                ],
            ),
        ],
        2,
    )
}

fn fig2_svg(out: &Path) -> Result<()> {
    let file = "series_hybrid.ron";
    let (series, ledger) = fig2_run(file, &fig2_patch, 100.0);
    let t = series.time();
    let col = |name: &str| -> Result<Vec<f64>> {
        series
            .column(name)
            .with_context(|| format!("no column {name}"))
    };
    let zip = |v: Vec<f64>, scale: f64| {
        t.iter()
            .copied()
            .zip(v.into_iter().map(|x| x * scale))
            .collect::<Vec<_>>()
    };
    let fuel = col("fuel_tank.fuel_w")?;
    let wheel = col("wheels.shaft_w")?;
    // Cumulative efficiencies: one run per end time (the ledger closes at the end of a run).
    let mut ttw = Vec::new();
    let mut ttw_kin = Vec::new();
    for k in 1..=50 {
        let until = 2.0 * k as f64;
        let (_, l) = fig2_run(file, &fig2_patch, until);
        let (a, b) = efficiencies(&l);
        ttw.push((until, a));
        ttw_kin.push((until, b));
    }
    let (avg, avg_kin) = efficiencies(&ledger);
    println!(
        "Figure 2: series_hybrid (initial SOC 0.45), 100 s: tank-to-wheel efficiency {avg:.4} (with kinetic energy {avg_kin:.4}), balance error {:.1e}\n",
        ledger.balance_rel_error()
    );
    render(
        &out.join("paper_fig2.svg"),
        "Figure 2: series hybrid (models/series_hybrid.ron), 100 s acceleration",
        &[
            panel(
                "powers",
                "t [s]",
                "power [kW]",
                vec![
                    line("fuel", zip(fuel, 1e-3), 1, Style::Solid),
                    line(
                        "engine shaft",
                        zip(col("engine_power_w")?, 1e-3),
                        3,
                        Style::Solid,
                    ),
                    line(
                        "battery",
                        zip(col("battery_power_w")?, 1e-3),
                        2,
                        Style::Solid,
                    ),
                    line(
                        "motor shaft",
                        zip(col("motor_power_w")?, 1e-3),
                        4,
                        Style::Solid,
                    ),
                    line("wheels (P_total)", zip(wheel, 1e-3), 0, Style::Solid),
                ],
            ),
            panel(
                "speed",
                "t [s]",
                "speed [m/s]",
                vec![
                    line("target", zip(col("target_mps")?, 1.0), 5, Style::Dashed),
                    line("vehicle", zip(col("speed_mps")?, 1.0), 0, Style::Solid),
                ],
            ),
            panel(
                "cumulative efficiency (ledger, ≤ 1)",
                "t [s]",
                "efficiency [-]",
                vec![
                    line("tank-to-wheel (road work)", ttw, 0, Style::Solid),
                    line("road work + kinetic energy", ttw_kin, 1, Style::Solid),
                    line(
                        format!("average over 100 s ({avg:.3})"),
                        vec![(0.0, avg), (100.0, avg)],
                        5,
                        Style::Dashed,
                    ),
                ],
            ),
        ],
        3,
    )
}

fn fig3_svg(out: &Path) -> Result<()> {
    let sweeps = fig3_sweeps();
    let panels: Vec<Panel> = sweeps
        .into_iter()
        .enumerate()
        .map(|(i, (label, xs, ys))| {
            panel(
                &format!("MESC vs {label}"),
                label,
                "MESC [kWh]",
                vec![line(
                    "MESC",
                    xs.into_iter().zip(ys).collect(),
                    i,
                    Style::Solid,
                )],
            )
        })
        .collect();
    render(
        &out.join("paper_fig3.svg"),
        "Figure 3: MESC (energy to SOC 0.1 or cut-off); base 50 Ah, 360 V, 50 A, 25 °C",
        &panels,
        2,
    )
}

fn fig4_svg(out: &Path) -> Result<()> {
    let h = 0.1;
    let mut charge = Vec::new();
    let mut discharge = Vec::new();
    for (i, &r) in FIG4_R_OHM.iter().enumerate() {
        for charging in [true, false] {
            let rc = RcEq25 {
                r_ohm: r,
                c_f: FIG4_C_F,
                eta: FIG4_ETA,
                current_a: FIG4_I_A,
                charging,
            };
            let q0 = if charging { 0.0 } else { FIG4_Q0_DISCHARGE_C };
            let sol: Vec<(f64, f64)> = rc
                .rk4(q0, h, 6000)
                .into_iter()
                .step_by(50)
                .take_while(|p| p.1 >= 0.0)
                .collect();
            let exact: Vec<(f64, f64)> = sol.iter().map(|&(t, _)| (t, rc.exact(q0, t))).collect();
            let name = format!("R = {r} Ω (τ = {} s)", rc.tau_s());
            let target = if charging {
                &mut charge
            } else {
                &mut discharge
            };
            target.push(line(
                format!("{name} RK4"),
                sol.into_iter().step_by(4).collect(),
                i,
                Style::Markers,
            ));
            target.push(line(format!("{name} exact"), exact, i, Style::Solid));
        }
    }
    render(
        &out.join("paper_fig4.svg"),
        "Figure 4: eq. 25, C = 5000 F, I = 2 A, η = 0.9: RK4 (dots), closed form (lines)",
        &[
            panel("charging: dQ/dt = I/η − Q/(RC)", "t [s]", "Q [C]", charge),
            panel(
                "discharging: dQ/dt = −I − Q/(RC), Q(0) = 400 C",
                "t [s]",
                "Q [C]",
                discharge,
            ),
        ],
        2,
    )
}

fn fig5_svg(out: &Path) -> Result<()> {
    let t_end = 1200.0;
    let p_bat = [10e3, 20e3, 30e3, 40e3];
    let p_em = [0.0, 5e3, 10e3, 20e3];
    let r0 = [0.05, 0.1, 0.2, 0.4];
    let a = p_bat
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            line(
                format!("P_bat = {} kW", p / 1e3),
                fig5_energy(p, 0.0, 0.1, t_end),
                i,
                Style::Solid,
            )
        })
        .collect();
    let b = p_em
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            line(
                format!("P_EM = {} kW", p / 1e3),
                fig5_energy(30e3, p, 0.1, t_end),
                i,
                Style::Solid,
            )
        })
        .collect();
    let c = r0
        .iter()
        .enumerate()
        .map(|(i, &r)| {
            line(
                format!("R0 = {r} Ω"),
                fig5_energy(30e3, 0.0, r, t_end),
                i,
                Style::Solid,
            )
        })
        .collect();
    render(
        &out.join("paper_fig5.svg"),
        "Figure 5: stored battery energy (18 kWh, 50 Ah, OCV 320–400 V, SOC 0.9 → 0.1)",
        &[
            panel("battery power (R0 = 0.1 Ω)", "t [s]", "energy [kWh]", a),
            panel(
                "generator power fed back (P_bat = 30 kW)",
                "t [s]",
                "energy [kWh]",
                b,
            ),
            panel(
                "internal resistance (P_bat = 30 kW)",
                "t [s]",
                "energy [kWh]",
                c,
            ),
        ],
        3,
    )
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dir] = args.as_slice() else {
        bail!("usage: cargo run --release --example paper -- OUTDIR");
    };
    let out = Path::new(dir);
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    print_table2();
    table3_svg(out)?;
    fig2_svg(out)?;
    fig3_svg(out)?;
    fig4_svg(out)?;
    fig5_svg(out)?;
    Ok(())
}
