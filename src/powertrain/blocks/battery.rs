//! The Battery block: a continuous block on the hybrid layer ([`Hybrid`], RK4 by default).
//!
//! Ports (docs/POWERTRAIN.md): → `load_w` (power_w, DC drawn by the inverter), `source_w`
//! (power_w, DC fed by a generator), `aux_w` (power_w, auxiliary load on the battery terminal);
//! ← `soc` (soc), `voltage_v` (voltage_v), `current_a` (current_a, positive discharging),
//! `max_discharge_w`, `max_charge_w` (power_w, available terminal powers as positive
//! magnitudes: the power limits of [`BatteryModel`], the resistance limit `V_oc²/(4R₀)` and
//! 0 at the SOC bounds).
//!
//! **Model.** The held terminal power request is `P = load_w − source_w + aux_w`. With `R₀ = 0`
//! and no RC branch the battery is the energy bucket (paper eqs. 4–5:
//! `dSOC/dt = −P_chem/E_max`, `P_chem = P/η` discharging, `P·η` charging); otherwise the
//! internal-resistance model of [`battery_model`](crate::powertrain::physics::battery) (current from the
//! quadratic, optional 1-RC branch); the lumped thermal model runs if configured.
//!
//! **State** `x = [SOC, V₁, T, E_chem, E_loss, E_rc, E_term, E_aux, E_req]` (see the index
//! constants): the physics, then the energies \[J\] of the ledger integrated with the same steps,
//! so `E_chem = E_term + E_loss + E_rc` holds to rounding: chemical energy released (net),
//! losses (efficiency, `I²R₀`, `V₁²/R₁`), energy stored in `C₁`, terminal energy delivered,
//! aux energy requested and terminal energy requested.
//!
//! **Limits.** The delivered power is the request limited by the power limits, the resistance
//! limit and the SOC bounds. If an input asks for more than the battery can deliver (or
//! accept), the battery delivers the limited power and emits all its outputs at once, so the
//! controller re-plans in the same instant; `E_req − E_term` is the energy requested but not
//! delivered ([`Battery::unserved_j`], probe `unserved_j`), which stays 0 while the controller
//! respects the limits.
//!
//! **Events.** Samples every `sample_period_s` from t = 0; state events SOC = `soc_min`
//! (falling: discharge is blocked, `max_discharge_w` drops to 0), SOC = `soc_max` (rising:
//! charging blocked, `max_charge_w` = 0), and the request crossing the resistance limit
//! `V_oc²/(4R₀)` (either way); each emits all outputs. A bound is released by the first input
//! after the SOC has moved back inside.
//!
//! **Ledger.** `battery_chemical_out = E_chem`, `battery_loss = E_loss`,
//! `rc_storage_change = E_rc`, `aux = E_aux` (the aux drawn from the terminal). `ledger(t)` and
//! `probe(t)` integrate a copy of the state from the last transition to `t`.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::devs::{Bag, Outbox, PortDecl, Time};
use crate::ode::{
    ContinuousSystem, CrossingDirection, Hybrid, HybridConfig, HybridError, Method, OutputReason,
};

use super::memo::Memo;
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Quantity};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::param::{require, ParamError};
use crate::powertrain::physics::battery::{BatteryModel, BatteryModelError, BatteryState};
use crate::powertrain::signal::{Msg, CURRENT_A, POWER_W, SOC, VOLTAGE_V};
use crate::powertrain::vehicle::{BatteryFacts, PackFacts, Vehicle};

/// Number of states.
pub const N: usize = 9;
/// Number of zero-crossing functions.
pub const G: usize = 3;
/// State index: SOC [-].
pub const X_SOC: usize = 0;
/// State index: RC voltage `V₁` \[V\].
pub const X_V1: usize = 1;
/// State index: temperature \[°C\].
pub const X_TEMP: usize = 2;
/// State index: chemical energy released, net \[J\].
pub const X_CHEM: usize = 3;
/// State index: losses \[J\].
pub const X_LOSS: usize = 4;
/// State index: energy stored in `C₁` since the start \[J\].
pub const X_RC: usize = 5;
/// State index: terminal energy delivered, net \[J\].
pub const X_TERM: usize = 6;
/// State index: aux energy \[J\].
pub const X_AUX: usize = 7;
/// State index: terminal energy requested, net \[J\].
pub const X_REQ: usize = 8;

fn default_sample_period_s() -> f64 {
    1.0
}
fn default_h_max_s() -> f64 {
    0.1
}

/// Battery block parameters. RON:
/// `(battery: (capacity: EnergyWh(66000.0), ocv: Constant(350.0), soc_min: 0.05),
///   initial_soc: 0.9, aux_w: 300.0)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// The battery physics.
    pub battery: BatteryModel,
    /// SOC at t = 0 [-], in [`soc_min`, `soc_max`].
    pub initial_soc: f64,
    /// Aux load on the terminal before any `aux_w` input arrives \[W\], ≥ 0 (default 0).
    #[serde(default)]
    pub aux_w: f64,
    /// Output sample period \[s\], > 0 (default 1).
    #[serde(default = "default_sample_period_s")]
    pub sample_period_s: f64,
    /// Integration method (default `Rk4`).
    #[serde(default)]
    pub method: Method,
    /// Maximum (RK4: nominal) step \[s\], > 0 (default 0.1).
    #[serde(default = "default_h_max_s")]
    pub h_max_s: f64,
}

/// An invalid battery block parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BatteryError {
    /// A parameter of `battery` (the field path is inside `battery.`; quoted in the message,
    /// so not also a `source()`: each message once).
    #[error("battery.{0}")]
    Battery(BatteryModelError),
    /// A block-level parameter violates its requirement.
    #[error(transparent)]
    Invalid(#[from] ParamError),
    /// The hybrid model could not be built (e.g. invalid RK45 tolerances in `method`; quoted
    /// in the message, so not also a `source()`).
    #[error("method: {0}")]
    Hybrid(HybridError),
}

impl From<BatteryModelError> for BatteryError {
    fn from(e: BatteryModelError) -> Self {
        BatteryError::Battery(e)
    }
}

impl From<HybridError> for BatteryError {
    fn from(e: HybridError) -> Self {
        BatteryError::Hybrid(e)
    }
}

impl BatteryError {
    /// The field path the error is about (`battery.soc_min`, `initial_soc`, `method`).
    pub fn field(&self) -> String {
        match self {
            BatteryError::Battery(BatteryModelError::Invalid(e)) => {
                format!("battery.{}", e.field())
            }
            BatteryError::Battery(BatteryModelError::Table { field, .. }) => {
                format!("battery.{field}")
            }
            BatteryError::Battery(BatteryModelError::MissingOcv) => "battery.ocv".into(),
            BatteryError::Invalid(e) => e.field().to_string(),
            BatteryError::Hybrid(_) => "method".into(),
        }
    }
}

impl BatteryParams {
    /// Checks every parameter, naming the field.
    pub fn validate(&self) -> Result<(), BatteryError> {
        self.battery.validate()?;
        let b = &self.battery;
        let e_j = b.energy_capacity_j();
        require(
            "battery.capacity",
            e_j,
            e_j.is_finite(),
            "the energy capacity [J] must be finite",
        )?;
        require(
            "initial_soc",
            self.initial_soc,
            self.initial_soc >= b.soc_min && self.initial_soc <= b.soc_max,
            format!(
                "must be in [battery.soc_min, battery.soc_max] = [{}, {}]",
                b.soc_min, b.soc_max
            ),
        )?;
        require(
            "aux_w",
            self.aux_w,
            self.aux_w >= 0.0,
            "must be finite and ≥ 0",
        )?;
        super::check_numerics(&self.method, self.h_max_s, self.sample_period_s)?;
        // A fixed step longer than about twice a time constant makes RK4 (and Euler) unstable:
        // the state oscillates and grows until it is NaN.
        if matches!(self.method, Method::Euler | Method::Rk4) {
            let taus = [
                b.rc.as_ref().map(|rc| rc.r1_ohm * rc.c1_f),
                b.thermal
                    .as_ref()
                    .map(|th| th.heat_capacity_j_per_k * th.thermal_resistance_k_per_w),
            ];
            if let Some(tau) = taus.into_iter().flatten().reduce(f64::min) {
                require(
                    "h_max_s",
                    self.h_max_s,
                    self.h_max_s <= 2.0 * tau,
                    "must be ≤ 2 × the shortest time constant (battery.rc r1_ohm·c1_f, \
                     battery.thermal heat_capacity·thermal_resistance) with a fixed-step \
                     method (Euler, Rk4), which is unstable beyond; use Rk45 or a smaller \
                     h_max_s",
                )?;
            }
        }
        Ok(())
    }
}

block_ports!(Battery {
    inputs: [
        /// Input `load_w`: DC power drawn by the inverter \[W\].
        LOAD_W: "load_w", POWER_W;
        /// Input `source_w`: DC power fed by a generator \[W\].
        SOURCE_W: "source_w", POWER_W;
        /// Input `aux_w`: auxiliary load on the terminal \[W\].
        AUX_W: "aux_w", POWER_W;
    ]
    outputs: [
        /// Output `soc`: state of charge [-].
        SOC_OUT: "soc", SOC;
        /// Output `voltage_v`: terminal voltage \[V\].
        VOLTAGE_OUT: "voltage_v", VOLTAGE_V;
        /// Output `current_a`: current \[A\], positive discharging.
        CURRENT_OUT: "current_a", CURRENT_A;
        /// Output `max_discharge_w`: available terminal discharge power \[W\].
        MAX_DISCHARGE_W: "max_discharge_w", POWER_W;
        /// Output `max_charge_w`: available terminal charge power \[W\] (a magnitude).
        MAX_CHARGE_W: "max_charge_w", POWER_W;
    ]
});

/// The operating point at a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Terminal power delivered \[W\] (positive discharging).
    pub power_w: f64,
    /// Terminal current \[A\].
    pub current_a: f64,
    /// Terminal voltage \[V\].
    pub voltage_v: f64,
    /// Chemical power \[W\].
    pub chemical_w: f64,
    /// Loss power \[W\].
    pub loss_w: f64,
    /// Rate of energy stored in `C₁` \[W\].
    pub rc_storage_w: f64,
    /// `d[SOC, V₁, T]/dt`.
    pub rates: BatteryState,
}

/// The battery's continuous system (wrapped by [`Battery`]).
#[derive(Clone, Debug)]
pub struct BatterySystem {
    p: BatteryModel,
    bucket: bool,
    e_max_j: f64,
    /// Charge capacity \[Ah\] (`BatteryModel::charge_capacity_ah`, computed once).
    q_ah: f64,
    load_w: f64,
    source_w: f64,
    aux_w: f64,
    /// Discharge blocked at `soc_min`.
    at_min: bool,
    /// Charging blocked at `soc_max`.
    at_max: bool,
    /// The last input asked for more than the battery can deliver or accept.
    limited: bool,
    /// Bucket chemical power for the last (terminal request \[W\], temperature \[°C\]): the
    /// efficiency table is looked up once per held input, not in every derivative evaluation.
    chem: Memo<2>,
}

fn bstate(x: &SVector<f64, N>) -> BatteryState {
    BatteryState {
        soc: x[X_SOC],
        v1_v: x[X_V1],
        temp_c: x[X_TEMP],
    }
}

impl BatterySystem {
    /// The terminal power requested, `load − source + aux` \[W\].
    pub fn request_w(&self) -> f64 {
        self.load_w - self.source_w + self.aux_w
    }

    /// The request after the SOC bounds and the power limits (not the resistance limit).
    fn bounded_request_w(&self, at_min: bool, at_max: bool) -> f64 {
        let mut p = self.request_w();
        if (at_min && p > 0.0) || (at_max && p < 0.0) {
            p = 0.0;
        }
        let dis = self.p.max_discharge_power_w.unwrap_or(f64::INFINITY);
        let chg = self.p.max_charge_power_w.unwrap_or(f64::INFINITY);
        p.clamp(-chg, dis)
    }

    /// The operating point at state `x` with the given SOC-bound flags.
    pub fn operating(&self, x: &SVector<f64, N>, at_min: bool, at_max: bool) -> OperatingPoint {
        let bs = bstate(x);
        let p_req = self.bounded_request_w(at_min, at_max);
        if self.bucket {
            let ocv = self.p.ocv_v(bs.soc);
            let chem = self.chem.get([p_req, bs.temp_c], || {
                self.p.bucket_chemical_power_w(p_req, bs.temp_c)
            });
            let current_a = p_req / ocv;
            let (v1_v, temp_c) = self.p.rc_and_thermal_rates(&bs, current_a);
            let rates = BatteryState {
                soc: -chem / self.e_max_j,
                v1_v,
                temp_c,
            };
            OperatingPoint {
                power_w: p_req,
                current_a,
                voltage_v: ocv,
                chemical_w: chem,
                loss_w: chem - p_req,
                rc_storage_w: 0.0,
                rates,
            }
        } else {
            let current_a = self.p.terminal_current(&bs, p_req).current_a();
            let (pb, rates) = self.p.balance_and_rates(&bs, current_a, self.q_ah);
            OperatingPoint {
                power_w: pb.terminal_w,
                current_a,
                voltage_v: self.p.terminal_voltage(&bs, current_a),
                chemical_w: pb.chemical_w,
                loss_w: pb.efficiency_loss_w + pb.r0_loss_w + pb.rc_loss_w,
                rc_storage_w: pb.rc_storage_rate_w,
                rates,
            }
        }
    }

    /// Available discharge power at `x` \[W\] (0 when blocked at `soc_min`).
    pub fn max_discharge_w(&self, x: &SVector<f64, N>, at_min: bool) -> f64 {
        if at_min {
            0.0
        } else {
            self.p.available_discharge_power_w(&bstate(x), None)
        }
    }

    /// Available charge power at `x` \[W\] (0 when blocked at `soc_max`).
    pub fn max_charge_w(&self, x: &SVector<f64, N>, at_max: bool) -> f64 {
        if at_max {
            0.0
        } else {
            self.p.available_charge_power_w(&bstate(x), None)
        }
    }

    /// Whether discharge is blocked at `soc_min` / charging at `soc_max`.
    pub fn bounds(&self) -> (bool, bool) {
        (self.at_min, self.at_max)
    }

    /// The battery parameters.
    pub fn params(&self) -> &BatteryModel {
        &self.p
    }

    /// The SOC-bound flags as the outputs report them: a bound still set in the dynamics is
    /// reported released once the SOC has moved back inside (the next input releases it).
    fn reported_bounds(&self, x: &SVector<f64, N>) -> (bool, bool) {
        (
            self.at_min && x[X_SOC] <= self.p.soc_min,
            self.at_max && x[X_SOC] >= self.p.soc_max,
        )
    }

    /// Emits every output: the operating point with `op_bounds`, the limits with `lim_bounds`.
    fn emit(
        &self,
        x: &SVector<f64, N>,
        op_bounds: (bool, bool),
        lim_bounds: (bool, bool),
        out: &mut Outbox<'_, Msg>,
    ) {
        let op = self.operating(x, op_bounds.0, op_bounds.1);
        out.send(Battery::SOC_OUT, Msg::Value(x[X_SOC]));
        // Without an OCV (a bucket in power alone) there is no voltage nor current to report.
        if self.p.ocv.is_some() {
            out.send(Battery::VOLTAGE_OUT, Msg::Value(op.voltage_v));
            out.send(Battery::CURRENT_OUT, Msg::Value(op.current_a));
        }
        out.send(
            Battery::MAX_DISCHARGE_W,
            Msg::Value(self.max_discharge_w(x, lim_bounds.0)),
        );
        out.send(
            Battery::MAX_CHARGE_W,
            Msg::Value(self.max_charge_w(x, lim_bounds.1)),
        );
    }
}

/// Names of the states, by index (errors).
const STATE_NAMES: [&str; N] = [
    "soc",
    "v1_v (RC voltage)",
    "temperature_c",
    "chemical_j",
    "loss_j",
    "rc_storage_j",
    "terminal_j",
    "aux_j",
    "requested_j",
];

impl ContinuousSystem<N, G> for BatterySystem {
    type Msg = Msg;

    fn state_name(&self, i: usize) -> &'static str {
        STATE_NAMES.get(i).copied().unwrap_or("?")
    }

    fn input_ports(&self) -> &[PortDecl] {
        Battery::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Battery::PORTS.outputs
    }

    fn derivative(&self, _t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>) {
        let op = self.operating(x, self.at_min, self.at_max);
        dx[X_SOC] = op.rates.soc;
        dx[X_V1] = op.rates.v1_v;
        dx[X_TEMP] = op.rates.temp_c;
        dx[X_CHEM] = op.chemical_w;
        dx[X_LOSS] = op.loss_w;
        dx[X_RC] = op.rc_storage_w;
        dx[X_TERM] = op.power_w;
        dx[X_AUX] = self.aux_w;
        dx[X_REQ] = self.request_w();
    }

    fn zero_crossings(&self, _t: f64, x: &SVector<f64, N>, g: &mut SVector<f64, G>) {
        g[0] = x[X_SOC] - self.p.soc_min;
        g[1] = x[X_SOC] - self.p.soc_max;
        g[2] = if self.bucket || self.p.r0_ohm == 0.0 {
            1.0
        } else {
            self.p.resistance_power_limit_w(&bstate(x))
                - self.bounded_request_w(self.at_min, self.at_max)
        };
    }

    fn directions(&self) -> [CrossingDirection; G] {
        [
            CrossingDirection::Falling,
            CrossingDirection::Rising,
            CrossingDirection::Either,
        ]
    }

    fn on_input(&mut self, _t: f64, x: &mut SVector<f64, N>, bag: Bag<'_, Msg>) {
        for (port, m) in bag.iter() {
            if let Some(v) = m.value() {
                match port {
                    Battery::LOAD_W => self.load_w = v,
                    Battery::SOURCE_W => self.source_w = v,
                    Battery::AUX_W => self.aux_w = v,
                    _ => {}
                }
            }
        }
        let soc = x[X_SOC];
        if self.at_min && soc > self.p.soc_min {
            self.at_min = false;
        }
        if self.at_max && soc < self.p.soc_max {
            self.at_max = false;
        }
        let p = self.request_w();
        self.limited =
            p > self.max_discharge_w(x, self.at_min) || -p > self.max_charge_w(x, self.at_max);
    }

    /// Only a limited request is answered at once (with the limits, module docs); otherwise
    /// the input output would be empty.
    fn output_after_input(&self) -> bool {
        self.limited
    }

    fn on_state_event(&mut self, _t: f64, _x: &mut SVector<f64, N>, fired: &[bool; G]) {
        self.at_min |= fired[0];
        self.at_max |= fired[1];
    }

    fn output(
        &self,
        _t: f64,
        x: &SVector<f64, N>,
        reason: OutputReason<G>,
        out: &mut Outbox<'_, Msg>,
    ) {
        let flags = (self.at_min, self.at_max);
        match reason {
            OutputReason::Sample => self.emit(x, flags, self.reported_bounds(x), out),
            OutputReason::StateEvent(fired) => {
                let after = (self.at_min || fired[0], self.at_max || fired[1]);
                self.emit(x, after, after, out)
            }
            OutputReason::Input => {
                if self.limited {
                    self.emit(x, flags, self.reported_bounds(x), out)
                }
            }
        }
    }
}

/// The Battery block; see the module docs.
pub struct Battery {
    hy: Hybrid<BatterySystem, N, G>,
}

impl Battery {
    /// A validated battery at `initial_soc`, relaxed RC branch, initial temperature.
    pub fn new(params: BatteryParams) -> Result<Battery, BatteryError> {
        params.validate()?;
        let b = params.battery;
        let s0 = b.initial_state(params.initial_soc);
        let mut x0 = SVector::<f64, N>::zeros();
        x0[X_SOC] = s0.soc;
        x0[X_V1] = s0.v1_v;
        x0[X_TEMP] = s0.temp_c;
        let sys = BatterySystem {
            bucket: b.is_bucket(),
            e_max_j: b.energy_capacity_j(),
            q_ah: b.charge_capacity_ah(),
            load_w: 0.0,
            source_w: 0.0,
            aux_w: params.aux_w,
            at_min: params.initial_soc <= b.soc_min,
            at_max: params.initial_soc >= b.soc_max,
            limited: false,
            chem: Memo::new(),
            p: b,
        };
        let config = HybridConfig {
            method: params.method,
            h_max_s: params.h_max_s,
            sample_period_s: Some(params.sample_period_s),
            output_on_input: true,
            ..HybridConfig::default()
        };
        Ok(Battery {
            hy: Hybrid::new(sys, x0, config)?,
        })
    }

    /// The wrapped continuous system.
    pub fn system(&self) -> &BatterySystem {
        self.hy.system()
    }
    /// The hybrid model.
    pub fn hybrid(&self) -> &Hybrid<BatterySystem, N, G> {
        &self.hy
    }
    /// Whether the battery uses the energy-bucket model.
    pub fn is_bucket(&self) -> bool {
        self.hy.system().bucket
    }

    /// The state at `t` ≥ the last transition: a copy integrated from the last transition with
    /// the model's method and step (the same steps the model itself will take).
    pub fn state_at(&self, t: Time) -> SVector<f64, N> {
        // Valid by construction (h_max > 0, finite times); on the impossible failure the state
        // of the last transition is the best answer.
        self.hy.state_at(t).unwrap_or(*self.hy.state())
    }

    /// Terminal energy requested but not delivered up to `t` \[J\] (0 while the requests stay
    /// within the limits).
    pub fn unserved_j(&self, t: Time) -> f64 {
        let x = self.state_at(t);
        x[X_REQ] - x[X_TERM]
    }
}

crate::forward_atomic!(Battery, hy, Msg);

impl Block for Battery {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let x = self.state_at(t);
        ledger.battery_chemical_out += x[X_CHEM];
        ledger.battery_loss += x[X_LOSS];
        ledger.rc_storage_change += x[X_RC];
        ledger.aux += x[X_AUX];
        // Requested but not delivered (the battery at a limit): see `Ledger::unserved`.
        ledger.unserved += x[X_REQ] - x[X_TERM];
    }
    fn probe(&self, t: Time, out: &mut Probe<'_>) {
        let x = self.state_at(t);
        let s = self.hy.system();
        let op = s.operating(&x, s.at_min, s.at_max);
        out.column("soc", x[X_SOC]);
        out.weighted(Quantity::Soc, x[X_SOC], s.params().energy_capacity_j());
        if s.params().ocv.is_some() {
            out.column("voltage_v", op.voltage_v);
            out.column("current_a", op.current_a);
        }
        out.column("power_w", op.power_w);
        out.quantity(Quantity::BatteryPower, op.power_w);
        out.column("temperature_c", x[X_TEMP]);
        out.column("v1_v", x[X_V1]);
        let (lo, hi) = s.reported_bounds(&x);
        out.column("max_discharge_w", s.max_discharge_w(&x, lo));
        out.column("max_charge_w", s.max_charge_w(&x, hi));
        out.column("unserved_j", x[X_REQ] - x[X_TERM]);
        out.quantity(Quantity::AtFloor, if lo { 1.0 } else { 0.0 });
    }
    /// The aux load is a load: ≥ 0 W (as the `aux_w` parameter).
    fn input_bounds(&self) -> &[(&'static str, f64, f64)] {
        &[("aux_w", 0.0, f64::INFINITY)]
    }
}

impl BlockType for Battery {
    const NAME: &'static str = "Battery";
    type Params = BatteryParams;
    fn validate(params: &BatteryParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Offers the pack's capacity (a bus sharing by capacity reads it) and SOC window (a
    /// controller's SOC buffers read it), and the first pack's model (the equivalent-consumption
    /// strategies and the DP optimum evaluate its chemical power).
    fn describe(params: &BatteryParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.battery, || BatteryFacts {
            model: params.battery.clone(),
            initial_soc: params.initial_soc,
            aux_w: params.aux_w,
        });
        Vehicle::offer_named(
            &mut vehicle.packs,
            PackFacts {
                capacity_j: params.battery.energy_capacity_j(),
                soc_min: params.battery.soc_min,
                soc_max: params.battery.soc_max,
            },
        );
    }
    fn time_steps(params: &BatteryParams) -> Vec<(&'static str, f64)> {
        vec![
            ("h_max_s", params.h_max_s),
            ("sample_period_s", params.sample_period_s),
        ]
    }
    fn build(params: &BatteryParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Battery::new(params.clone()).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
#[path = "battery_tests.rs"]
mod tests;
