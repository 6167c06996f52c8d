//! The computations behind `cargo run --release --example paper` and `tests/paper.rs`: each
//! table and figure of the paper that can be reproduced, as plain data (no plotting here).
//! `docs/PAPER.md` states the assumptions; this file is included by the test with `#[path]`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use evdevs::cycle::DriveCycle;
use evdevs::ode::{Integrator, Method};
use evdevs::powertrain::battery_model::{
    BatteryModel, BatteryState, Capacity, ChargeEfficiency, Ocv,
};
use evdevs::powertrain::{CombustionEngine, EfficiencyMap, Ledger, Table1D};
use evdevs::report::Series;
use evdevs::run::{run, RunOptions};
use evdevs::topology::{self, LoadOptions};
use nalgebra::SVector;

/// Rounds to two decimals (the printed precision of Table 2's SOC column).
pub fn round2(x: f64) -> f64 {
    (x * 100.0 + 1e-9).round() / 100.0
}

// ───────────────────────────── Table 2 ─────────────────────────────

/// Table 2's printed SOC column, k = 0..10.
pub const TABLE2_SOC: [f64; 11] = [
    0.60, 0.57, 0.54, 0.50, 0.47, 0.43, 0.40, 0.37, 0.34, 0.31, 0.28,
];
/// Battery energy capacity used to reproduce Table 2 \[J\] (116.7 Wh): any value in
/// [417.1, 424.2] kJ reproduces rows 1–6; 420 kJ is the round value inside.
pub const TABLE2_E_MAX_J: f64 = 420_000.0;
/// The paper's engine efficiency in Table 2 (`P_ICE = 0.9·P_fuel`).
pub const TABLE2_ETA_ICE: f64 = 0.9;

/// Fuel power of Table 2 over the step ending at `t_k`, as a function of the step's start time
/// \[W\]: 13 000 W rising by 500 W per second.
pub fn table2_fuel_power_w(t_start_s: f64) -> f64 {
    13_000.0 + 500.0 * t_start_s
}

/// One row of the reproduced Table 2.
#[derive(Clone, Copy, Debug)]
pub struct Table2Row {
    pub k: usize,
    pub t_s: f64,
    /// `P_fuel^(k)` \[W\] (NaN in row 0, printed "-").
    pub p_fuel_w: f64,
    pub p_ice_w: f64,
    pub p_em_w: f64,
    pub p_total_w: f64,
    pub soc: f64,
}

/// The paper's constant-ratio engine: `P_ICE = η_ICE·P_fuel` (eq. 1) with η = 0.9, through
/// the project's [`CombustionEngine`] (eq. 8 with a constant map).
pub fn table2_engine() -> CombustionEngine {
    CombustionEngine {
        max_power_w: 100_000.0,
        efficiency: ron::from_str::<EfficiencyMap>("Constant(0.9)").expect("constant map"),
        idle_fuel_w: 0.0,
        fuel_lhv_j_per_kg: 43.2e6,
        fuel_density_kg_per_l: 0.75,
    }
}

/// Energy bucket (eqs. 4–5) of capacity `e_max_j` \[J\], lossless (η = 1).
pub fn bucket(e_max_j: f64) -> BatteryModel {
    BatteryModel {
        capacity: Capacity::EnergyWh(e_max_j / 3600.0),
        ocv: Some(Ocv::Constant(360.0)),
        r0_ohm: 0.0,
        rc: None,
        thermal: None,
        efficiency: ChargeEfficiency::Constant(1.0),
        soc_min: 0.0,
        soc_max: 1.0,
        max_discharge_power_w: None,
        max_charge_power_w: None,
    }
}

/// Table 2 reproduced: the powers from eqs. 1 and 3, `P_EM = P_fuel − P_ICE` (the constant
/// 10 % share), and the SOC by the Euler update of the paper's §6.2 with `P_in = 0`,
/// `P_out = P_bat = P_total` (eq. 12), Δt = 1 s: the energy bucket `dE/dt = −P_bat`,
/// `SOC = E/E_max` (eqs. 4–5) stepped by the crate's Euler integrator.
pub fn table2(e_max_j: f64) -> Vec<Table2Row> {
    let engine = table2_engine();
    let battery = bucket(e_max_j);
    let p_total = |t: f64| {
        let p_fuel = table2_fuel_power_w(t);
        let p_ice = engine.shaft_power_for_fuel(p_fuel);
        let p_em = p_fuel - p_ice;
        (p_fuel, p_ice, p_em, p_ice + p_em)
    };
    let f = |t: f64, _x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>| {
        dx[0] = battery.bucket_energy_rate_w(p_total(t).3, 25.0);
    };
    let mut integ = Integrator::<1>::new(Method::Euler);
    let mut x = SVector::<f64, 1>::new(battery.energy_from_soc(0.6));
    let mut rows = vec![Table2Row {
        k: 0,
        t_s: 0.0,
        p_fuel_w: f64::NAN,
        p_ice_w: f64::NAN,
        p_em_w: f64::NAN,
        p_total_w: f64::NAN,
        soc: battery.soc_from_energy(x[0]),
    }];
    for k in 1..=10 {
        let t0 = (k - 1) as f64;
        integ.step(&f, t0, &mut x, 1.0);
        let (p_fuel_w, p_ice_w, p_em_w, p_total_w) = p_total(t0);
        rows.push(Table2Row {
            k,
            t_s: k as f64,
            p_fuel_w,
            p_ice_w,
            p_em_w,
            p_total_w,
            soc: battery.soc_from_energy(x[0]),
        });
    }
    rows
}

/// Rows k ≥ 1 whose SOC, rounded to two decimals, equals the printed Table 2 value.
pub fn table2_matching_rows(soc: &[f64]) -> Vec<usize> {
    (1..=10)
        .filter(|&k| (round2(soc[k]) - TABLE2_SOC[k]).abs() < 1e-9)
        .collect()
}

/// Bounds on the mean SOC drop rate \[1/s\] that the printed column implies over three spans,
/// from each printed value ±0.005: (max over k 0→2, min over k 2→5, max over k 5→10).
/// The middle span needs a faster drop than both neighbours, so no model whose drop rate is
/// monotone in time (constant, or rising with the rising power) can print the whole column.
pub fn table2_rate_bounds() -> (f64, f64, f64) {
    let lo = |k: usize| TABLE2_SOC[k] - 0.005;
    let hi = |k: usize| TABLE2_SOC[k] + 0.005;
    let max_0_2 = (TABLE2_SOC[0] - lo(2)) / 2.0;
    let min_2_5 = (lo(2) - hi(5)) / 3.0;
    let max_5_10 = (hi(5) - lo(10)) / 5.0;
    (max_0_2, min_2_5, max_5_10)
}

// ───────────────────────────── Table 3 ─────────────────────────────

/// Table 1/3's printed `P_total` column \[kW\], k = 1..10 (row 0 is 0).
pub const TABLE1_P_TOTAL_KW: [f64; 10] = [
    40.962, 40.448, 39.94, 39.436, 38.936, 38.44, 37.95, 37.462, 36.98, 36.5,
];
/// Table 3's printed RK4 SOC (%) and Euler SOC (%), k = 0..10.
pub const TABLE3_RK4_PCT: [f64; 11] = [
    50.0, 50.3, 50.6, 50.9, 51.2, 51.5, 51.8, 52.1, 52.4, 52.7, 53.0,
];
pub const TABLE3_EULER_PCT: [f64; 11] = [
    49.5, 50.2, 50.5, 50.7, 50.9, 51.2, 51.5, 51.9, 52.2, 52.6, 52.9,
];

/// The ODE behind our Table 3: the paper's SOC equation (eqs. 4–5, 11–13) with the battery
/// *charged* by `P_total(t)` (Table 1's SOC rises), `dSOC/dt = P_total(t)/E_max`, and a demand
/// that decays like Table 1's column, `P_total(t) = P₀·e^(−λt)` fitted through its first
/// (0.1 s, 40.962 kW) and last (1 s, 36.5 kW) rows. `E_max` makes the exact SOC go from 0.50
/// to 0.53 in 1 s, as in the table.
#[derive(Clone, Copy, Debug)]
pub struct Table3Ode {
    pub p0_w: f64,
    pub lambda_per_s: f64,
    pub e_max_j: f64,
    pub soc0: f64,
}

impl Table3Ode {
    pub fn paper() -> Self {
        let lambda = (40.962f64 / 36.5).ln() / 0.9;
        let p0 = 40_962.0 * (0.1 * lambda).exp();
        let energy_1s = p0 / lambda * (1.0 - (-lambda).exp());
        Table3Ode {
            p0_w: p0,
            lambda_per_s: lambda,
            e_max_j: energy_1s / 0.03,
            soc0: 0.5,
        }
    }
    pub fn p_total_w(&self, t: f64) -> f64 {
        self.p0_w * (-self.lambda_per_s * t).exp()
    }
    /// Closed form `SOC(t) = SOC₀ + P₀/(λ·E_max)·(1 − e^(−λt))`.
    pub fn exact(&self, t: f64) -> f64 {
        self.soc0
            + self.p0_w / (self.lambda_per_s * self.e_max_j)
                * (1.0 - (-self.lambda_per_s * t).exp())
    }
    /// `n` steps of `h` with `method`; the SOC at k = 0..n.
    pub fn solve(&self, method: Method, h: f64, n: usize) -> Vec<f64> {
        let f = |t: f64, _x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>| {
            dx[0] = self.p_total_w(t) / self.e_max_j;
        };
        let mut integ = Integrator::<1>::new(method);
        let mut x = SVector::<f64, 1>::new(self.soc0);
        let mut out = vec![x[0]];
        for k in 0..n {
            integ.step(&f, k as f64 * h, &mut x, h);
            out.push(x[0]);
        }
        out
    }
}

/// One row of our Table 3.
#[derive(Clone, Copy, Debug)]
pub struct Table3Row {
    pub k: usize,
    pub t_s: f64,
    pub p_total_w: f64,
    pub exact: f64,
    pub rk4: f64,
    pub euler: f64,
}

/// Table 3 with Δt = 0.1 s, 10 steps.
pub fn table3() -> Vec<Table3Row> {
    let ode = Table3Ode::paper();
    let h = 0.1;
    let rk4 = ode.solve(Method::Rk4, h, 10);
    let euler = ode.solve(Method::Euler, h, 10);
    (0..=10)
        .map(|k| {
            let t = k as f64 * h;
            Table3Row {
                k,
                t_s: t,
                p_total_w: ode.p_total_w(t),
                exact: ode.exact(t),
                rk4: rk4[k],
                euler: euler[k],
            }
        })
        .collect()
}

// ───────────────────────────── eq. 25 ─────────────────────────────

/// Paper eq. 25, the RC charge equations: charging `dQ/dt = I/η − Q/(R·C)`, discharging
/// `dQ/dt = −I − Q/(R·C)`, with a constant current magnitude `I` \[A\] and `Q` in coulombs.
#[derive(Clone, Copy, Debug)]
pub struct RcEq25 {
    pub r_ohm: f64,
    pub c_f: f64,
    pub eta: f64,
    pub current_a: f64,
    pub charging: bool,
}

impl RcEq25 {
    pub fn tau_s(&self) -> f64 {
        self.r_ohm * self.c_f
    }
    /// The source term: `I/η` charging, `−I` discharging \[A\].
    pub fn source_a(&self) -> f64 {
        if self.charging {
            self.current_a / self.eta
        } else {
            -self.current_a
        }
    }
    pub fn dq_dt(&self, q: f64) -> f64 {
        self.source_a() - q / self.tau_s()
    }
    /// Steady state `Q∞ = τ·source` \[C\].
    pub fn q_inf(&self) -> f64 {
        self.tau_s() * self.source_a()
    }
    /// Closed form `Q(t) = Q∞ + (Q₀ − Q∞)·e^(−t/τ)`.
    pub fn exact(&self, q0: f64, t: f64) -> f64 {
        self.q_inf() + (q0 - self.q_inf()) * (-t / self.tau_s()).exp()
    }
    /// RK4 (the crate's integrator) with step `h`, `n` steps: `(t, Q)` at k = 0..n.
    pub fn rk4(&self, q0: f64, h: f64, n: usize) -> Vec<(f64, f64)> {
        let f = |_t: f64, x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>| dx[0] = self.dq_dt(x[0]);
        let mut integ = Integrator::<1>::new(Method::Rk4);
        let mut x = SVector::<f64, 1>::new(q0);
        let mut out = vec![(0.0, q0)];
        for k in 0..n {
            integ.step(&f, k as f64 * h, &mut x, h);
            out.push(((k + 1) as f64 * h, x[0]));
        }
        out
    }
}

/// Figure 4's resistances \[Ω\] (C = 5000 F as in the paper, so τ = 25…200 s).
pub const FIG4_R_OHM: [f64; 4] = [0.005, 0.01, 0.02, 0.04];
/// Figure 4's capacitance \[F\], current \[A\] and charging efficiency (the paper's 5000 F,
/// its "2 A maximum rate" and "90 %" example).
pub const FIG4_C_F: f64 = 5000.0;
pub const FIG4_I_A: f64 = 2.0;
pub const FIG4_ETA: f64 = 0.9;
/// Initial charge of the discharge curves \[C\].
pub const FIG4_Q0_DISCHARGE_C: f64 = 400.0;

// ───────────────────────────── Figure 3 ─────────────────────────────

/// The battery of Figure 3 (the internal-resistance model of `battery_model.rs` plus the lumped
/// thermal model, with a temperature-dependent series resistance):
/// `OCV(SOC) = V_nom·(0.8889 + 0.2222·SOC)` (320…400 V for 360 V), `dSOC/dt = −I/(3600·Q)`,
/// `C_th·dT/dt = I²R₀(T) − (T − T_amb)/R_th`, `R₀(T) = R₀,₂₅·e^(−α(T − 25 °C))`,
/// terminal voltage `V = OCV − I·R₀(T)`.
#[derive(Clone, Copy, Debug)]
pub struct MescBattery {
    pub capacity_ah: f64,
    pub v_nom: f64,
    pub current_a: f64,
    pub ambient_c: f64,
    pub r0_25_ohm: f64,
    /// α \[1/K\].
    pub r0_alpha_per_k: f64,
    pub heat_capacity_j_per_k: f64,
    pub thermal_resistance_k_per_w: f64,
    pub soc_start: f64,
    pub soc_min: f64,
    /// Cut-off voltage as a fraction of `V_nom`.
    pub v_cut_frac: f64,
}

impl Default for MescBattery {
    fn default() -> Self {
        MescBattery {
            capacity_ah: 50.0,
            v_nom: 360.0,
            current_a: 50.0,
            ambient_c: 25.0,
            r0_25_ohm: 0.1,
            r0_alpha_per_k: 0.03,
            heat_capacity_j_per_k: 60_000.0,
            thermal_resistance_k_per_w: 0.05,
            soc_start: 1.0,
            soc_min: 0.1,
            v_cut_frac: 0.85,
        }
    }
}

impl MescBattery {
    pub fn ocv(&self, soc: f64) -> f64 {
        self.v_nom * (0.8889 + 0.2222 * soc)
    }
    pub fn r0(&self, temp_c: f64) -> f64 {
        self.r0_25_ohm * (-self.r0_alpha_per_k * (temp_c - 25.0)).exp()
    }
    pub fn terminal_v(&self, soc: f64, temp_c: f64) -> f64 {
        self.ocv(soc) - self.current_a * self.r0(temp_c)
    }
    /// Maximum energy storage capacity \[J\]: the terminal energy `∫V·I dt` delivered at the
    /// constant current from `soc_start` until SOC reaches `soc_min` or the terminal voltage
    /// the cut-off `v_cut_frac·V_nom`, whichever is first (RK4, 1 s steps, last step
    /// interpolated linearly to the limit).
    pub fn mesc_j(&self) -> f64 {
        let i = self.current_a;
        let f = |_t: f64, x: &SVector<f64, 3>, dx: &mut SVector<f64, 3>| {
            let r0 = self.r0(x[1]);
            dx[0] = -i / (3600.0 * self.capacity_ah);
            dx[1] = (i * i * r0 - (x[1] - self.ambient_c) / self.thermal_resistance_k_per_w)
                / self.heat_capacity_j_per_k;
            dx[2] = (self.ocv(x[0]) - i * r0) * i;
        };
        let v_cut = self.v_cut_frac * self.v_nom;
        let margin = |x: &SVector<f64, 3>| {
            (x[0] - self.soc_min).min((self.terminal_v(x[0], x[1]) - v_cut) / self.v_nom)
        };
        let mut x = SVector::<f64, 3>::new(self.soc_start, self.ambient_c, 0.0);
        if margin(&x) <= 0.0 {
            return 0.0;
        }
        let mut integ = Integrator::<3>::new(Method::Rk4);
        let h = 1.0;
        let mut t = 0.0;
        loop {
            let prev = x;
            integ.step(&f, t, &mut x, h);
            t += h;
            let (m0, m1) = (margin(&prev), margin(&x));
            if m1 <= 0.0 {
                let s = m0 / (m0 - m1);
                return prev[2] + s * (x[2] - prev[2]);
            }
            if t > 1.0e6 {
                return x[2];
            }
        }
    }
}

/// The four sweeps of Figure 3: (label, x values, MESC \[kWh\]).
pub fn fig3_sweeps() -> Vec<(&'static str, Vec<f64>, Vec<f64>)> {
    let base = MescBattery::default();
    let sweep = |xs: Vec<f64>, set: &dyn Fn(&mut MescBattery, f64)| {
        let ys = xs
            .iter()
            .map(|&v| {
                let mut b = base;
                set(&mut b, v);
                b.mesc_j() / 3.6e6
            })
            .collect();
        (xs, ys)
    };
    let lin = |a: f64, b: f64, n: usize| -> Vec<f64> {
        (0..n)
            .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
            .collect()
    };
    let (x1, y1) = sweep(lin(10.0, 100.0, 19), &|b, v| b.capacity_ah = v);
    let (x2, y2) = sweep(lin(200.0, 800.0, 25), &|b, v| b.v_nom = v);
    let (x3, y3) = sweep(lin(10.0, 300.0, 30), &|b, v| b.current_a = v);
    let (x4, y4) = sweep(lin(-20.0, 45.0, 27), &|b, v| b.ambient_c = v);
    vec![
        ("capacity [Ah]", x1, y1),
        ("nominal voltage [V]", x2, y2),
        ("discharge current [A]", x3, y3),
        ("ambient temperature [°C]", x4, y4),
    ]
}

// ───────────────────────────── Figure 5 ─────────────────────────────

/// Figure 5's battery: 50 Ah, OCV 320…400 V (18 kWh), internal resistance `r0_ohm`, no RC,
/// no thermal model, η = 1, starting at SOC 0.9, SOC bounds 0.1…1.
pub fn fig5_battery(r0_ohm: f64) -> BatteryModel {
    BatteryModel {
        capacity: Capacity::ChargeAh {
            charge_ah: 50.0,
            nominal_voltage_v: 360.0,
        },
        ocv: Some(Ocv::Table(
            Table1D::new(vec![0.0, 1.0], vec![320.0, 400.0]).expect("table"),
        )),
        r0_ohm,
        rc: None,
        thermal: None,
        efficiency: ChargeEfficiency::Constant(1.0),
        soc_min: 0.1,
        soc_max: 1.0,
        max_discharge_power_w: None,
        max_charge_power_w: None,
    }
}

/// Stored (chemical) energy \[kWh\] against time \[s\] for a battery delivering `p_bat_w` to the
/// motor while a generator (the "electromagnetic power" of the paper) feeds `p_em_w` back: the
/// terminal power is `p_bat_w − p_em_w`, the current solves `R₀I² − OCV·I + P = 0`, and the SOC
/// follows `BatteryModel::derivative` (RK4, 1 s). Stops at `soc_min`.
pub fn fig5_energy(p_bat_w: f64, p_em_w: f64, r0_ohm: f64, t_end_s: f64) -> Vec<(f64, f64)> {
    let b = fig5_battery(r0_ohm);
    let p = p_bat_w - p_em_w;
    let f = |_t: f64, x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>| {
        let s = BatteryState {
            soc: x[0],
            v1_v: 0.0,
            temp_c: 25.0,
        };
        let i = b.terminal_current(&s, p).current_a();
        dx[0] = b.derivative(&s, i).soc;
    };
    let e_max_kwh = b.energy_capacity_wh() / 1000.0;
    let mut integ = Integrator::<1>::new(Method::Rk4);
    let mut x = SVector::<f64, 1>::new(0.9);
    let mut out = vec![(0.0, x[0] * e_max_kwh)];
    let h = 1.0;
    let mut t = 0.0;
    while t < t_end_s && x[0] > b.soc_min {
        integ.step(&f, t, &mut x, h);
        t += h;
        if (t as u64) % 10 == 0 || x[0] <= b.soc_min {
            out.push((t, x[0] * e_max_kwh));
        }
    }
    out
}

// ───────────────────────────── Figure 2 ─────────────────────────────

pub fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

/// The synthetic 100 s acceleration of Figure 2: 0 → 22 m/s in 30 s, then easing to 28 m/s.
pub fn fig2_cycle() -> DriveCycle {
    DriveCycle::from_points(
        "paper_fig2",
        &[
            (0.0, 0.0),
            (5.0, 3.0),
            (30.0, 22.0),
            (60.0, 27.0),
            (100.0, 28.0),
        ],
    )
    .expect("valid cycle")
}

/// Loads a bundled topology with the Figure 2 cycle; `patch` rewrites the RON text first.
pub fn load_model(file: &str, patch: &dyn Fn(String) -> String) -> topology::Model {
    let path = models_dir().join(file);
    let text = patch(std::fs::read_to_string(&path).expect("bundled model"));
    let parsed = topology::parse_str(&text, &path).expect("model parses");
    topology::build(
        parsed,
        &path,
        &LoadOptions {
            cycle: Some(fig2_cycle()),
            ..LoadOptions::default()
        },
    )
    .expect("model builds")
}

/// The series hybrid starting below its thermostat's low SOC (0.45 instead of 0.55), so the
/// engine runs from t = 0.
pub fn fig2_patch(text: String) -> String {
    text.replace("initial_soc: 0.55", "initial_soc: 0.45")
}

/// Run `file` (patched) over the Figure 2 cycle up to `until_s`: the series (0.5 s) and ledger.
pub fn fig2_run(file: &str, patch: &dyn Fn(String) -> String, until_s: f64) -> (Series, Ledger) {
    let mut model = load_model(file, patch);
    let r = run(
        &mut model,
        &RunOptions {
            until_s: Some(until_s),
            sample_s: 0.5,
            ..RunOptions::default()
        },
    )
    .expect("run");
    (r.series, r.ledger)
}

/// Cumulative efficiencies from t = 0 to `t`: tank-to-wheel (road work over sources, the
/// ledger's definition) and the same with the vehicle's kinetic energy counted as useful.
pub fn efficiencies(l: &Ledger) -> (f64, f64) {
    let s = l.sources();
    if s <= 0.0 {
        return (0.0, 0.0);
    }
    (
        l.tank_to_wheel_efficiency(),
        (l.aero + l.rolling + l.grade + l.kinetic_change) / s,
    )
}
