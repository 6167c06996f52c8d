//! The paper's reproducible studies (docs/PAPER.md): Table 2, Table 3, eq. 25 and the
//! tank-to-wheel efficiency bound that eq. 21 violates.

#[path = "../examples/paper/studies.rs"]
mod studies;

use evdevs::ode::Method;
use evdevs::powertrain::battery_model::RcBranch;
use studies::*;

#[test]
fn table2_power_columns_are_exact() {
    let rows = table2(TABLE2_E_MAX_J);
    for r in &rows[1..] {
        let p_fuel = 13_000.0 + 500.0 * (r.k as f64 - 1.0);
        assert_eq!(r.p_fuel_w, p_fuel);
        assert!((r.p_ice_w - 0.9 * p_fuel).abs() < 1e-9, "row {}", r.k);
        assert!((r.p_em_w - 0.1 * p_fuel).abs() < 1e-9, "row {}", r.k);
        assert!((r.p_total_w - p_fuel).abs() < 1e-9, "row {}", r.k);
    }
}

#[test]
fn table2_soc_rows_1_to_6_match_and_7_to_10_cannot() {
    let soc: Vec<f64> = table2(TABLE2_E_MAX_J).iter().map(|r| r.soc).collect();
    assert_eq!(soc[0], 0.6);
    assert_eq!(table2_matching_rows(&soc), vec![1, 2, 3, 4, 5, 6]);
    // Any capacity in [417.1, 424.2] kJ prints rows 1–6; none prints all ten rows.
    for e in [417_100.0, 420_000.0, 424_200.0] {
        let s: Vec<f64> = table2(e).iter().map(|r| r.soc).collect();
        assert_eq!(
            table2_matching_rows(&s),
            vec![1, 2, 3, 4, 5, 6],
            "E_max = {e}"
        );
    }
    let mut best = 0;
    for e_kj in 300..=700 {
        let s: Vec<f64> = table2(e_kj as f64 * 1e3).iter().map(|r| r.soc).collect();
        best = best.max(table2_matching_rows(&s).len());
    }
    assert_eq!(best, 6, "no capacity reproduces more than six rows");
    // Why: the printed column needs a faster mean drop over k = 2→5 than over both 0→2 and
    // 5→10, while P_total only rises; a constant drop cannot do it either.
    let (max_0_2, min_2_5, max_5_10) = table2_rate_bounds();
    assert!(min_2_5 > max_0_2 && min_2_5 > max_5_10);
    for d_micro in 30_000..=35_000 {
        let d = d_micro as f64 * 1e-6;
        let s: Vec<f64> = (0..=10).map(|k| 0.6 - d * k as f64).collect();
        assert!(table2_matching_rows(&s).len() <= 8);
    }
}

#[test]
fn table3_rk4_is_closer_to_the_exact_solution_than_euler_at_every_step() {
    let rows = table3();
    assert_eq!(rows.len(), 11);
    assert_eq!(rows[0].rk4, rows[0].exact);
    assert_eq!(rows[0].euler, rows[0].exact);
    for r in &rows[1..] {
        let (e_rk4, e_euler) = ((r.rk4 - r.exact).abs(), (r.euler - r.exact).abs());
        assert!(e_rk4 < e_euler, "k = {}: {e_rk4} vs {e_euler}", r.k);
        assert!(e_rk4 < 1e-9 && e_euler < 1e-3, "k = {}", r.k);
    }
    // The ODE reproduces Table 1/3's endpoints and its P_total column to ±0.05 kW.
    assert!((rows[10].exact - 0.53).abs() < 1e-12);
    for k in 1..=10 {
        assert!(
            (rows[k].p_total_w / 1e3 - TABLE1_P_TOTAL_KW[k - 1]).abs() < 0.05,
            "k = {k}"
        );
    }
    // The printed RK4 column (percent, one decimal) is our RK4 solution rounded.
    for r in &rows {
        assert!(
            (100.0 * r.rk4 - TABLE3_RK4_PCT[r.k]).abs() <= 0.05 + 1e-9,
            "k = {}",
            r.k
        );
    }
    // Euler's global error is first order: halving the step halves it.
    let ode = Table3Ode::paper();
    let e1 = (ode.solve(Method::Euler, 0.1, 10)[10] - ode.exact(1.0)).abs();
    let e2 = (ode.solve(Method::Euler, 0.05, 20)[20] - ode.exact(1.0)).abs();
    assert!((e1 / e2 - 2.0).abs() < 0.05, "{}", e1 / e2);
}

#[test]
fn eq25_rc_charging_and_discharging_rk4_matches_the_closed_form() {
    for &r in &FIG4_R_OHM {
        for charging in [true, false] {
            let rc = RcEq25 {
                r_ohm: r,
                c_f: FIG4_C_F,
                eta: FIG4_ETA,
                current_a: FIG4_I_A,
                charging,
            };
            let q0 = if charging { 0.0 } else { FIG4_Q0_DISCHARGE_C };
            for (t, q) in rc.rk4(q0, 0.1, 3000) {
                let exact = rc.exact(q0, t);
                assert!(
                    (q - exact).abs() <= 1e-9 * exact.abs().max(1.0),
                    "R = {r}, t = {t}"
                );
            }
        }
    }
    // The paper's own parameters: R = 0.01 Ω, C = 5000 F (τ = 50 s); Q∞ = τ·I/η.
    let rc = RcEq25 {
        r_ohm: 0.01,
        c_f: 5000.0,
        eta: 0.9,
        current_a: 2.0,
        charging: true,
    };
    let q = rc.rk4(0.0, 0.1, 10_000).last().unwrap().1; // 1000 s = 20 τ
    assert!((q - 50.0 * 2.0 / 0.9).abs() < 1e-3);
    // With η = 1, eq. 25 is the Thevenin RC branch of battery_model.rs with Q = C₁·V₁:
    // C₁·dV₁/dt = I − Q/(R₁C₁).
    let branch = RcBranch {
        r1_ohm: 0.01,
        c1_f: 5000.0,
    };
    let mut b = bucket(1e6);
    b.rc = Some(branch.clone());
    let rc1 = RcEq25 { eta: 1.0, ..rc };
    for (v1, i) in [(0.0, 2.0), (0.01, 2.0), (0.03, 5.0)] {
        let mut x = b.initial_state(0.5);
        x.v1_v = v1;
        let dv1 = b.derivative(&x, i).v1_v;
        let rc_i = RcEq25 {
            current_a: i,
            ..rc1
        };
        assert!((branch.c1_f * dv1 - rc_i.dq_dt(branch.c1_f * v1)).abs() < 1e-12);
    }
}

#[test]
fn figure3_and_figure5_trends() {
    let sweeps = fig3_sweeps();
    let rising = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0]);
    let falling = |v: &[f64]| v.windows(2).all(|w| w[1] < w[0]);
    assert!(rising(&sweeps[0].2), "MESC rises with capacity");
    assert!(rising(&sweeps[1].2), "MESC rises with voltage");
    assert!(falling(&sweeps[2].2), "MESC falls with current");
    assert!(rising(&sweeps[3].2), "MESC rises with temperature");
    // Figure 5: at 30 kW, a larger resistance drains the stored energy faster (not slower, as
    // the paper says); generator power slows the drain.
    let at = |v: &[(f64, f64)], t: f64| v.iter().find(|p| p.0 >= t).unwrap().1;
    let e_lo = at(&fig5_energy(30e3, 0.0, 0.05, 600.0), 600.0);
    let e_hi = at(&fig5_energy(30e3, 0.0, 0.4, 600.0), 600.0);
    assert!(e_hi < e_lo);
    let e_gen = at(&fig5_energy(30e3, 10e3, 0.1, 600.0), 600.0);
    assert!(e_gen > at(&fig5_energy(30e3, 0.0, 0.1, 600.0), 600.0));
}

#[test]
fn tank_to_wheel_efficiency_of_bundled_models_is_at_most_one() {
    let identity = |s: String| s;
    let mut seen = 0;
    for file in [
        "series_hybrid.ron",
        "hev_prius.ron",
        "conv_fusion.ron",
        "parallel_hybrid.ron",
        "bev_bolt.ron",
    ] {
        if !models_dir().join(file).exists() {
            continue;
        }
        let (_, l) = fig2_run(file, &identity, 100.0);
        let (ttw, with_kinetic) = efficiencies(&l);
        assert!(
            l.balance_rel_error() < 1e-6,
            "{file}: {}",
            l.balance_rel_error()
        );
        assert!(ttw > 0.0 && ttw <= 1.0, "{file}: {ttw}");
        assert!(with_kinetic <= 1.0, "{file}: {with_kinetic}");
        seen += 1;
    }
    assert!(seen >= 1);
    // Figure 2's run: the engine runs from t = 0 and fuel is the main source.
    let (_, l) = fig2_run("series_hybrid.ron", &fig2_patch, 100.0);
    assert!(l.fuel > 0.0);
    let (ttw, _) = efficiencies(&l);
    assert!(ttw < 1.0);
    // Eq. 21's 236.03 kJ / 118.39 kJ = 1.99 would need E_total > E_fuel: our model's ratio of
    // road work to fuel over the same kind of run stays below 1.
    let paper_ratio: f64 = std::hint::black_box(236.03) / 118.39;
    assert!(paper_ratio > 1.0 && ttw < 1.0);
}
