//! The dynamic-programming (DP) optimum of a hybrid's fuel over a drive cycle
//! (`evdevs optimum`, docs/STRATEGIES.md): the least fuel any control sequence could use,
//! charge-sustaining, with the components' own models.
//!
//! **Backward-facing model.** Step `k` of the cycle's own time steps, from `(t_k, v_k)` to
//! `(t_{k+1}, v_{k+1})`, asks at the wheels the constant power
//! `P_k = m_eff·(v_{k+1}² − v_k²)/(2·Δt) + (F_aero(v̄) + F_roll(θ_k) + F_grade(θ_k))·v̄`
//! (`v̄` the mean speed, `θ_k` the grade at `t_k`). The controls of a step are engine off plus
//! `controls` engine shaft powers spread evenly over the range worth trying
//! ([`ControllerContext::engine_range_w`]); each is an operating point of the controller's own
//! [`Candidate`] evaluation — the engine and motor maps and limits (the motor's torque limit
//! and the regeneration rules at `v̄`), inverter and generator, the battery's terminal limits
//! and its aux load — or infeasible. Those are computed once per step, not per SOC.
//!
//! **State and transition.** SOC on an even grid over the battery's `[soc_min, soc_max]`
//! containing the initial SOC as a node. A control held over the step moves the SOC by
//! `Δt·dSOC/dt` with the battery model's own rate for that terminal power
//! ([`BatteryModel::held_power_rates`]) at the node's SOC, the RC branch relaxed and the
//! temperature at its start value (explicit Euler over the step: exact for the energy bucket,
//! whose rate does not depend on the SOC). Leaving the window, or passing the resistance limit,
//! is infeasible.
//!
//! **Cost-to-go.** `J_N(s) = TERMINAL_PENALTY·E_max·(s_0 − s)⁺` (a finite but prohibitive
//! price on ending below the initial SOC `s_0`: see [`TERMINAL_PENALTY`]);
//! `J_k(s) = min_u [F_k(u)·Δt + J_{k+1}(s + ΔSOC_k(s, u))]`, `J_{k+1}` interpolated linearly
//! between nodes; leaving the SOC window costs the edge node's cost-to-go plus a prohibitive
//! [`WINDOW_PENALTY`] per unit SOC beyond it (finite, see there); a control beyond the
//! battery's resistance limit is infeasible. Braking steps also offer all-friction braking (what
//! the Battery does at its SOC ceiling). The forward pass starts at the initial SOC and
//! re-minimises at every step at the continuous SOC it has reached (not the nearest node), so
//! the trajectory is the one the tabulated cost-to-go prefers; the figures are that
//! trajectory's fuel and final SOC, which must end less than one grid step below `s_0` (else
//! the optimum is refused as not charge-sustaining).
//!
//! Not modelled (the forward simulation has them): the Driver's control of the speed (the DP
//! follows the trace exactly), the RC branch and temperature of the battery, the engine's power
//! ramp and its own aux load, and any cost of starting the engine.

use std::path::PathBuf;

use rayon::prelude::*;

use crate::cycle::DriveCycle;
use crate::powertrain::controller::{Budget, Candidate, ControllerContext};
use crate::powertrain::physics::battery::{BatteryModel, BatteryState};
use crate::powertrain::physics::grade::{piecewise_at, GradeProfile};
use crate::powertrain::physics::road_load::grade_angle;
use crate::powertrain::vehicle::{BatteryFacts, Vehicle};
use crate::topology::Model;

/// Default number of SOC grid points.
pub const DEFAULT_SOC_POINTS: usize = 301;
/// Default number of engine powers per step (plus engine off).
pub const DEFAULT_CONTROLS: usize = 41;
/// Fewest SOC grid points.
pub const MIN_SOC_POINTS: usize = 3;
/// Most SOC grid points.
pub const MAX_SOC_POINTS: usize = 100_001;
/// Most cost-to-go entries (cycle points × SOC points, 8 bytes each: 1.6 GB).
pub const MAX_TABLE_ENTRIES: f64 = 2e8;
/// Fewest engine powers per step.
pub const MIN_CONTROLS: usize = 2;
/// Most engine powers per step.
pub const MAX_CONTROLS: usize = 10_000;
/// Default `regen_min_speed_mps` without a Controller's \[m/s\] (the Controller's default).
const DEFAULT_REGEN_MIN_SPEED_MPS: f64 = 0.5;
/// Terminal cost \[J of fuel per J of stored energy\] of ending below the initial SOC: far
/// above any equivalence factor (2–4), so the optimum ends at or above it whenever it can, and
/// finite, so that the linear interpolation of the cost-to-go does not stop a state from which
/// the initial SOC is reached only over several steps of less than one grid spacing (the
/// boundary problem of an infinite penalty).
pub const TERMINAL_PENALTY: f64 = 100.0;
/// Cost \[J of fuel per J of stored energy\] of leaving the SOC window, beyond the edge
/// node's cost-to-go: ten times [`TERMINAL_PENALTY`], so the optimum stays in the window
/// whenever it can. Finite for the same reason: an infinite cost next to the edge would,
/// through the interpolation, spread one node inwards at every step that drifts towards it
/// (an aux load at standstill), until the whole grid is infeasible.
pub const WINDOW_PENALTY: f64 = 1000.0;
/// Relative slack of "final SOC at or above the initial" and of the window bounds.
const SOC_SLACK: f64 = 1e-12;

/// Why the optimum cannot be computed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OptimumError {
    /// The topology is not a hybrid the DP can plan: it lacks a part.
    #[error("{}: the DP optimum needs a hybrid with wheels, an engine, a battery pack and a fuel: {missing}", path.display())]
    NotHybrid {
        /// The topology file.
        path: PathBuf,
        /// What is missing.
        missing: &'static str,
    },
    /// A grid size is out of range.
    #[error("{field} = {value}: must be in {min}..={max}")]
    Grid {
        /// `soc_points` or `controls`.
        field: &'static str,
        /// The value given.
        value: usize,
        /// Smallest allowed.
        min: usize,
        /// Largest allowed.
        max: usize,
    },
    /// The topology has a part the DP does not plan.
    #[error("{}: the DP optimum plans one battery pack wired to the inverter and one traction motor; this topology has {what}", path.display())]
    Unsupported {
        /// The topology file.
        path: PathBuf,
        /// What it has.
        what: String,
    },
    /// The cost-to-go tables would not fit in memory.
    #[error("{steps} cycle steps x {soc_points} SOC points: more than {MAX_TABLE_ENTRIES:e} cost-to-go entries (8 bytes each); use fewer --soc-points or a coarser cycle")]
    TooLarge {
        /// Cycle steps.
        steps: usize,
        /// SOC points.
        soc_points: usize,
    },
    /// A step of the cycle asks for more than the powertrain can give.
    #[error("{}: infeasible cycle \"{cycle}\": at t = {time_s} s it asks {demand_kw:.1} kW at the wheels (speed {speed_mps:.2} m/s), beyond what the engine, motor and battery limits allow (--allow-infeasible plans the most they give there)", path.display())]
    Infeasible {
        /// The topology file.
        path: PathBuf,
        /// The cycle.
        cycle: String,
        /// Start of the step \[s\].
        time_s: f64,
        /// Wheel power of the step \[kW\].
        demand_kw: f64,
        /// Mean speed of the step \[m/s\].
        speed_mps: f64,
    },
    /// No control sequence keeps the SOC in the window and ends at the initial SOC.
    #[error("{}: cycle \"{cycle}\": no control sequence keeps the SOC within [{soc_min}, {soc_max}] and ends at the initial SOC {soc_initial} (refine the grids, or the battery cannot sustain this cycle)", path.display())]
    NotSustainable {
        /// The topology file.
        path: PathBuf,
        /// The cycle.
        cycle: String,
        /// SOC window and start [-].
        soc_min: f64,
        /// See `soc_min`.
        soc_max: f64,
        /// See `soc_min`.
        soc_initial: f64,
    },
}

/// The grids and the thread use of [`optimum`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptimumOptions {
    /// SOC grid points over the window (the grid is shifted so the initial SOC is a node; one
    /// point fewer when the shift leaves no room for the last).
    pub soc_points: usize,
    /// Engine shaft powers per step, plus engine off.
    pub controls: usize,
    /// Spread each step's SOC grid over the rayon pool (results identical either way).
    pub parallel: bool,
    /// Plan a step that asks more than the powertrain can give at the most it can give (the
    /// forward model then misses the trace there), with a warning and the shortfall reported,
    /// instead of failing with [`OptimumError::Infeasible`].
    pub allow_infeasible: bool,
}

impl Default for OptimumOptions {
    fn default() -> Self {
        OptimumOptions {
            soc_points: DEFAULT_SOC_POINTS,
            controls: DEFAULT_CONTROLS,
            parallel: false,
            allow_infeasible: false,
        }
    }
}

/// One step of the optimal trajectory, from `time_s` to the next step's. Powers \[W\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptimumStep {
    /// Start of the step \[s\].
    pub time_s: f64,
    /// Mean speed over the step \[m/s\].
    pub speed_mps: f64,
    /// Wheel power demand (negative: braking).
    pub demand_w: f64,
    /// SOC at the start [-].
    pub soc: f64,
    /// Engine shaft power (0: off).
    pub engine_w: f64,
    /// Motor shaft power (negative: generating).
    pub motor_w: f64,
    /// Friction brake power at the wheel.
    pub brake_w: f64,
    /// Battery terminal power, aux included (positive: discharging).
    pub battery_w: f64,
    /// Engine fuel power.
    pub fuel_w: f64,
}

impl OptimumStep {
    /// The values in the order of the trajectory CSV's columns
    /// ([`TRAJECTORY_COLUMNS`](super::ems::TRAJECTORY_COLUMNS)).
    pub fn values(&self) -> [f64; 9] {
        [
            self.time_s,
            self.speed_mps,
            self.demand_w,
            self.soc,
            self.engine_w,
            self.motor_w,
            self.brake_w,
            self.battery_w,
            self.fuel_w,
        ]
    }
}

/// The DP optimum of a cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Optimum {
    /// The topology's name.
    pub topology: String,
    /// The cycle's name.
    pub cycle: String,
    /// Least fuel \[kg\].
    pub fuel_kg: f64,
    /// Least fuel per distance \[L/100 km\] (the cycle's distance).
    pub fuel_l_per_100km: f64,
    /// SOC at the start and at the end of the optimal trajectory [-].
    pub soc_initial: f64,
    /// See `soc_initial`.
    pub soc_final: f64,
    /// SOC grid points used.
    pub soc_points: usize,
    /// Engine powers per step (plus engine off).
    pub controls: usize,
    /// The tabulated cost-to-go at the initial SOC \[J\]: the fuel energy of the optimum as the
    /// grid sees it, plus the terminal penalty if it ends below the initial SOC.
    pub cost_j: f64,
    /// Wall time of the DP \[s\] (preparation, backward and forward passes).
    pub seconds: f64,
    /// The cycle's distance \[m\].
    pub distance_m: f64,
    /// The optimal trajectory, one entry per cycle step.
    pub trajectory: Vec<OptimumStep>,
    /// Steps planned at less than the cycle asks ([`OptimumOptions::allow_infeasible`]).
    pub infeasible_steps: usize,
    /// Wheel energy those steps miss \[J\].
    pub shortfall_j: f64,
    /// What the caller should say about the result (a final SOC well above the initial, steps
    /// beyond the powertrain).
    pub warnings: Vec<String>,
}

/// One feasible control of a step.
#[derive(Clone, Copy, Debug)]
struct Control {
    engine_w: f64,
    motor_w: f64,
    brake_w: f64,
    battery_w: f64,
    fuel_w: f64,
}

/// One cycle step and its controls (`controls[from..to]` of the problem).
#[derive(Clone, Copy, Debug)]
struct Step {
    time_s: f64,
    dt_s: f64,
    speed_mps: f64,
    demand_w: f64,
    from: usize,
    to: usize,
}

/// The SOC grid: `lo + i·h`, `i < n`, with the initial SOC at node `i0`.
#[derive(Clone, Copy, Debug)]
struct Grid {
    lo: f64,
    h: f64,
    n: usize,
    i0: usize,
    /// Cost \[J per unit SOC\] of landing outside the grid, beyond the edge node's.
    outside_j_per_soc: f64,
}

impl Grid {
    /// `points` nodes over `[soc_min, soc_max]` shifted so that `soc0` is one; landing outside
    /// costs `outside_j_per_soc` per unit SOC beyond the edge.
    fn new(soc0: f64, soc_min: f64, soc_max: f64, points: usize, outside_j_per_soc: f64) -> Grid {
        let h = (soc_max - soc_min) / (points - 1) as f64;
        let below = ((soc0 - soc_min) / h * (1.0 + SOC_SLACK)).floor().max(0.0) as usize;
        let above = ((soc_max - soc0) / h * (1.0 + SOC_SLACK)).floor().max(0.0) as usize;
        Grid {
            lo: soc0 - below as f64 * h,
            h,
            n: below + above + 1,
            i0: below,
            outside_j_per_soc,
        }
    }

    fn soc(&self, i: usize) -> f64 {
        self.lo + i as f64 * self.h
    }

    /// `J(s)` interpolated linearly between nodes; ∞ next to an ∞ node with a non-zero weight
    /// (or for NaN); outside the grid, the edge node's plus `outside_j_per_soc` per unit SOC
    /// beyond it.
    fn interpolate(&self, j: &[f64], s: f64) -> f64 {
        let x = (s - self.lo) / self.h;
        let top = (self.n - 1) as f64;
        if x.is_nan() {
            return f64::INFINITY;
        }
        if x < 0.0 {
            return j[0] + self.outside_j_per_soc * (-x * self.h);
        }
        if x > top {
            return j[self.n - 1] + self.outside_j_per_soc * ((x - top) * self.h);
        }
        let a = (x.floor() as usize).min(self.n - 1);
        let w = x - a as f64;
        if w <= 0.0 || a + 1 >= self.n {
            return j[a];
        }
        let (ja, jb) = (j[a], j[a + 1]);
        if ja.is_infinite() || jb.is_infinite() {
            return f64::INFINITY;
        }
        ja + w * (jb - ja)
    }
}

/// The prepared problem: the steps of the cycle with their feasible controls.
struct Problem {
    battery: BatteryModel,
    q_ah: f64,
    grid: Grid,
    steps: Vec<Step>,
    controls: Vec<Control>,
    /// The energy bucket's `dSOC/dt` \[1/s\] of each control, which does not depend on the SOC
    /// (NaN: infeasible); none for the other battery models, evaluated per SOC.
    bucket_rates: Option<Vec<f64>>,
    /// Steps planned below their demand, the first one's `(t [s], shortfall [W])`, and the
    /// wheel energy missed \[J\] ([`OptimumOptions::allow_infeasible`]).
    relaxed: (usize, Option<(f64, f64)>, f64),
}

impl Problem {
    /// Tabulates the bucket's SOC rates ([`Problem::bucket_rates`]) when the battery is one.
    fn with_bucket_rates(mut self) -> Problem {
        if self.battery.is_bucket() {
            // The bucket's rate depends on the temperature only (the start one).
            let x = self.battery.initial_state(0.5);
            let rate = |c: &Control| {
                self.battery
                    .held_power_rates(&x, c.battery_w, self.q_ah)
                    .map_or(f64::NAN, |(r, _)| r)
            };
            self.bucket_rates = Some(self.controls.iter().map(rate).collect());
        }
        self
    }

    /// The SOC change over step `s` of control number `i` held from battery state `x`; `None`
    /// beyond the resistance limit.
    fn transition(&self, s: &Step, i: usize, x: &BatteryState) -> Option<f64> {
        if let Some(r) = &self.bucket_rates {
            let rate = r[i];
            return (!rate.is_nan()).then_some(rate * s.dt_s);
        }
        let c = &self.controls[i];
        let (rate, _) = self.battery.held_power_rates(x, c.battery_w, self.q_ah)?;
        Some(rate * s.dt_s)
    }

    /// The least `fuel·Δt + J_next(soc + ΔSOC)` over the step's controls from `soc`, with the
    /// control's index and its `ΔSOC`; `(∞, None)` when none is feasible.
    fn best(&self, s: &Step, j_next: &[f64], soc: f64) -> (f64, Option<(usize, f64)>) {
        // V₁ relaxed, the start temperature.
        let x = self.battery.initial_state(soc);
        let mut best = (f64::INFINITY, None);
        for i in s.from..s.to {
            let Some(ds) = self.transition(s, i, &x) else {
                continue;
            };
            let j = self.controls[i].fuel_w * s.dt_s + self.grid.interpolate(j_next, soc + ds);
            if j < best.0 {
                best = (j, Some((i, ds)));
            }
        }
        best
    }
}

/// The DP optimum of `model` (a loaded topology) over `cycle`.
pub fn optimum(
    model: &Model,
    cycle: &DriveCycle,
    opts: &OptimumOptions,
) -> Result<Optimum, OptimumError> {
    let start = std::time::Instant::now();
    check_grid(
        "soc_points",
        opts.soc_points,
        MIN_SOC_POINTS,
        MAX_SOC_POINTS,
    )?;
    check_grid("controls", opts.controls, MIN_CONTROLS, MAX_CONTROLS)?;
    let v = &model.vehicle;
    let (wheels, facts) = plannable(v, &model.path)?;
    if (cycle.num_points() as f64) * opts.soc_points as f64 > MAX_TABLE_ENTRIES {
        return Err(OptimumError::TooLarge {
            steps: cycle.num_points() - 1,
            soc_points: opts.soc_points,
        });
    }
    let ctx = ControllerContext::for_vehicle(v);
    let grades = step_grades(v.road.as_ref(), cycle);
    let problem = prepare(v, &ctx, &facts, wheels, cycle, &grades, opts).map_err(|(t, s)| {
        OptimumError::Infeasible {
            path: model.path.clone(),
            cycle: cycle.name().to_string(),
            time_s: t,
            demand_kw: s.demand_w / 1000.0,
            speed_mps: s.speed_mps,
        }
    })?;
    let tables = backward(&problem, opts.parallel);
    let not_sustainable = || OptimumError::NotSustainable {
        path: model.path.clone(),
        cycle: cycle.name().to_string(),
        soc_min: facts.model.soc_min,
        soc_max: facts.model.soc_max,
        soc_initial: facts.initial_soc,
    };
    let (trajectory, soc_final, fuel_j) =
        forward(&problem, &tables, facts.initial_soc).ok_or_else(not_sustainable)?;
    let g = problem.grid;
    let mut warnings =
        end_check(&facts, &trajectory, soc_final, g.h).ok_or_else(not_sustainable)?;
    let (infeasible_steps, first, shortfall_j) = problem.relaxed;
    if let Some((t, w)) = first {
        warnings.push(format!(
            "the cycle asks more than the powertrain gives at {infeasible_steps} steps (first at \
             t = {t} s, {:.1} kW short; {:.4} kWh at the wheels in all): there the optimum plans \
             the most the limits give, and the forward model misses the trace",
            w / 1000.0,
            shortfall_j / 3.6e6
        ));
    }
    let lhv = ctx.engine.as_ref().map_or(1.0, |e| e.fuel_lhv_j_per_kg);
    let distance_m = cycle.distance_m();
    let litres = fuel_j / model.fuel_energy_density_j_per_l;
    Ok(Optimum {
        topology: model.name.clone(),
        cycle: cycle.name().to_string(),
        fuel_kg: fuel_j / lhv,
        fuel_l_per_100km: if distance_m > 0.0 {
            litres * 100.0 / (distance_m / 1000.0)
        } else {
            0.0
        },
        soc_initial: facts.initial_soc,
        soc_final,
        soc_points: g.n,
        controls: opts.controls,
        cost_j: tables[0][g.i0],
        seconds: start.elapsed().as_secs_f64(),
        distance_m,
        trajectory,
        infeasible_steps,
        shortfall_j,
        warnings,
    })
}

/// The warnings of a trajectory that ends at or above the initial SOC within one spacing `h`
/// and stays in the window (to `h`); `None` when it does not.
fn end_check(
    facts: &BatteryFacts,
    trajectory: &[OptimumStep],
    soc_final: f64,
    h: f64,
) -> Option<Vec<String>> {
    let (lo, hi) = (facts.model.soc_min - h, facts.model.soc_max + h);
    let in_window = trajectory
        .iter()
        .map(|t| t.soc)
        .chain([soc_final])
        .all(|x| x >= lo && x <= hi);
    if soc_final < facts.initial_soc - h || !in_window {
        return None;
    }
    let mut warnings = Vec::new();
    if soc_final > facts.initial_soc + h {
        warnings.push(format!(
            "the optimum ends {:.4} above the initial SOC, more than one SOC spacing ({h:.4}): \
             its fuel includes charging that; refine --controls",
            soc_final - facts.initial_soc,
        ));
    }
    Some(warnings)
}

/// The wheels and the battery of a vehicle the DP can plan: wheels, an engine, a fuel tank,
/// one traction motor, one battery pack wired to the inverter (no DC network).
fn plannable<'v>(
    v: &'v Vehicle,
    path: &std::path::Path,
) -> Result<(&'v crate::powertrain::vehicle::WheelFacts, BatteryFacts), OptimumError> {
    let not = |missing| OptimumError::NotHybrid {
        path: path.to_path_buf(),
        missing,
    };
    let unsupported = |what: String| OptimumError::Unsupported {
        path: path.to_path_buf(),
        what,
    };
    let wheels = v.wheels.as_ref().ok_or_else(|| not("no Wheels"))?;
    let facts = v.battery.clone().ok_or_else(|| not("no Battery"))?;
    if v.engine.is_none() {
        return Err(not("no Engine"));
    }
    if v.fuel.is_none() {
        return Err(not("no FuelTank"));
    }
    if v.traction_machine().is_none() {
        return Err(not("no Motor"));
    }
    if v.packs.len() > 1 {
        return Err(unsupported(format!("{} battery packs", v.packs.len())));
    }
    if v.machines.len() > 1 {
        return Err(unsupported(format!(
            "{} traction machines",
            v.machines.len()
        )));
    }
    if let Some(n) = v.dc_network {
        return Err(unsupported(format!("a {n}")));
    }
    Ok((wheels, facts))
}

/// The grade [-] of each cycle step as the forward model's Road gives it: `FromCycle`, the
/// mean of the step's end grades (the Road's own rule); `ByTime`, the profile at the step's
/// middle; `ByDistance`, at the position of the step's middle along the trace; `Flat` or no
/// Road, 0.
fn step_grades(road: Option<&GradeProfile>, cycle: &DriveCycle) -> Vec<f64> {
    let (ts, vs, gs) = (cycle.time_s(), cycle.speed_mps(), cycle.grade());
    let n = ts.len() - 1;
    let mut x = 0.0;
    (0..n)
        .map(|k| {
            let dt = ts[k + 1] - ts[k];
            let x_mid = x + 0.25 * (vs[k] + 0.5 * (vs[k] + vs[k + 1])) * dt;
            x += 0.5 * (vs[k] + vs[k + 1]) * dt;
            match road {
                Some(GradeProfile::FromCycle) => 0.5 * (gs[k] + gs[k + 1]),
                Some(GradeProfile::ByTime(p)) => piecewise_at(p, 0.5 * (ts[k] + ts[k + 1])),
                Some(GradeProfile::ByDistance(p)) => piecewise_at(p, x_mid),
                Some(GradeProfile::Flat) | None => 0.0,
            }
        })
        .collect()
}

fn check_grid(
    field: &'static str,
    value: usize,
    min: usize,
    max: usize,
) -> Result<(), OptimumError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(OptimumError::Grid {
            field,
            value,
            min,
            max,
        })
    }
}

/// The steps and their feasible controls; `Err((t, step))` at the first step without any.
fn prepare(
    v: &Vehicle,
    ctx: &ControllerContext,
    facts: &BatteryFacts,
    wheels: &crate::powertrain::vehicle::WheelFacts,
    cycle: &DriveCycle,
    grades: &[f64],
    opts: &OptimumOptions,
) -> Result<Problem, (f64, Step)> {
    let b = &facts.model;
    let regen_min = v.regen_min_speed_mps.unwrap_or(DEFAULT_REGEN_MIN_SPEED_MPS);
    let (ts, vs) = (cycle.time_s(), cycle.speed_mps());
    let rl = &wheels.road_load;
    let m_eff = rl.effective_mass_kg();
    let max_dis = b.max_discharge_power_w.unwrap_or(f64::INFINITY);
    let max_chg = b.max_charge_power_w.unwrap_or(f64::INFINITY);
    let n = ts.len() - 1;
    let mut steps = Vec::with_capacity(n);
    let mut controls = Vec::with_capacity(n * (opts.controls + 1));
    let mut relaxed = (0, None, 0.0);
    for k in 0..n {
        let dt = ts[k + 1] - ts[k];
        let (v0, v1) = (vs[k], vs[k + 1]);
        let vm = 0.5 * (v0 + v1);
        let theta = grade_angle(grades[k]);
        let road = rl.aero_force_n(vm) + rl.rolling_force_n(theta) + rl.grade_force_n(theta);
        let demand =
            m_eff * (v1 * v1 - v0 * v0) / (2.0 * dt) + if vm > 0.0 { road * vm } else { 0.0 };
        let budget = ctx.budget(regen_min, vm, max_dis, max_chg, facts.aux_w.max(0.0));
        let from = controls.len();
        push_controls(ctx, demand, &budget, opts.controls, &mut controls);
        if controls.len() == from && opts.allow_infeasible && demand > 0.0 {
            if let Some(d) = most_deliverable(ctx, demand, &budget, opts.controls) {
                push_controls(ctx, d, &budget, opts.controls, &mut controls);
                relaxed.0 += 1;
                relaxed.1 = relaxed.1.or(Some((ts[k], demand - d)));
                relaxed.2 += (demand - d) * dt;
            }
        }
        let step = Step {
            time_s: ts[k],
            dt_s: dt,
            speed_mps: vm,
            demand_w: demand,
            from,
            to: controls.len(),
        };
        if step.to == step.from {
            return Err((ts[k], step));
        }
        steps.push(step);
    }
    Ok(Problem {
        battery: b.clone(),
        q_ah: b.charge_capacity_ah(),
        grid: Grid::new(
            facts.initial_soc,
            b.soc_min,
            b.soc_max,
            opts.soc_points,
            WINDOW_PENALTY * b.energy_capacity_j(),
        ),
        steps,
        controls,
        bucket_rates: None,
        relaxed,
    }
    .with_bucket_rates())
}

/// The largest wheel power \[W\] below `demand` with a feasible control (bisection to 1 W);
/// none when not even 0 has one. Only for steps beyond the powertrain.
fn most_deliverable(ctx: &ControllerContext, demand: f64, b: &Budget, m: usize) -> Option<f64> {
    let mut probe = Vec::with_capacity(m + 2);
    let mut feasible = |d: f64| {
        probe.clear();
        push_controls(ctx, d, b, m, &mut probe);
        !probe.is_empty()
    };
    if !feasible(0.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, demand);
    while hi - lo > 1.0 {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// Engine off and `m` engine powers over the step's useful range, the feasible ones.
fn push_controls(
    ctx: &ControllerContext,
    demand: f64,
    b: &Budget,
    m: usize,
    out: &mut Vec<Control>,
) {
    let (lo, hi) = ctx.engine_range_w(demand, b);
    let to_control = |c: Candidate| Control {
        engine_w: c.engine_w,
        motor_w: c.motor_w,
        brake_w: c.brake_w,
        battery_w: c.battery_w,
        fuel_w: c.fuel_w,
    };
    if let Some(c) = ctx.candidate(demand, 0.0, b) {
        out.push(to_control(c));
        if demand < 0.0 && c.motor_w < 0.0 && b.aux_w <= b.max_discharge_w {
            // All friction: what the Battery does at its SOC ceiling (its charge limit is 0).
            out.push(Control {
                engine_w: 0.0,
                motor_w: 0.0,
                brake_w: -demand,
                battery_w: b.aux_w,
                fuel_w: 0.0,
            });
        }
    }
    let mut push = |p: f64| {
        if let Some(c) = ctx.candidate(demand, p, b) {
            out.push(to_control(c));
        }
    };
    if hi > 0.0 {
        for j in 0..m {
            let p = lo + (hi - lo) * j as f64 / (m - 1) as f64;
            if p > 0.0 {
                push(p);
            }
        }
    }
}

/// The cost-to-go tables `J_0 … J_N` \[J of fuel\] over the grid.
fn backward(p: &Problem, parallel: bool) -> Vec<Vec<f64>> {
    let g = p.grid;
    let mut tables = vec![vec![0.0; g.n]; p.steps.len() + 1];
    let per_soc = TERMINAL_PENALTY * p.battery.energy_capacity_j();
    for (i, j) in tables[p.steps.len()].iter_mut().enumerate() {
        *j = per_soc * (g.soc(g.i0) - g.soc(i)).max(0.0);
    }
    for k in (0..p.steps.len()).rev() {
        let (head, tail) = tables.split_at_mut(k + 1);
        let (cur, next) = (&mut head[k], &tail[0]);
        let s = &p.steps[k];
        let node = |(i, j): (usize, &mut f64)| *j = p.best(s, next, g.soc(i)).0;
        if parallel {
            cur.par_iter_mut().enumerate().for_each(node);
        } else {
            cur.iter_mut().enumerate().for_each(node);
        }
    }
    tables
}

/// The optimal trajectory from `soc0`: `(steps, final SOC, fuel J)`; `None` when a step has
/// no feasible control from the SOC reached (every one beyond the resistance limit).
fn forward(p: &Problem, tables: &[Vec<f64>], soc0: f64) -> Option<(Vec<OptimumStep>, f64, f64)> {
    let mut soc = soc0;
    let mut fuel_j = 0.0;
    let mut out = Vec::with_capacity(p.steps.len());
    for (k, s) in p.steps.iter().enumerate() {
        let (i, ds) = p.best(s, &tables[k + 1], soc).1?;
        let c = p.controls[i];
        out.push(OptimumStep {
            time_s: s.time_s,
            speed_mps: s.speed_mps,
            demand_w: s.demand_w,
            soc,
            engine_w: c.engine_w,
            motor_w: c.motor_w,
            brake_w: c.brake_w,
            battery_w: c.battery_w,
            fuel_w: c.fuel_w,
        });
        fuel_j += c.fuel_w * s.dt_s;
        soc += ds;
    }
    Some((out, soc, fuel_j))
}

#[cfg(test)]
mod tests;
