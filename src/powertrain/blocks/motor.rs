//! The Motor block: a zero-delay electric machine (FASTSim conventions, paper eqs. 2, 9).
//!
//! Ports (docs/POWERTRAIN.md): → `request_w` (power_w, requested shaft power, negative to
//! regenerate); ← `shaft_w` (power_w, the shaft power delivered, the request clamped to
//! `±max_power_w`), `elec_w` (power_w, the electrical power drawn, negative when
//! regenerating): motoring `P_elec = P_shaft/η(P_shaft/P_max)`, regenerating
//! `P_elec = P_shaft·η_regen` (η_regen = `regen_efficiency`, default the map at zero load).
//! Books `motor_loss = ∫(P_elec − P_shaft) dt` (≥ 0).
//!
//! With a `torque_limit` and the vehicle speed on the optional `speed_mps` input, the shaft
//! power is also clamped to `F_max·max(v, min_speed_mps)` (F_max = T_max·G/r), in both
//! directions: the force the Wheels then apply (`P/max(v, v_min)`) never exceeds what the
//! machine's torque allows. Until a speed arrives only `±max_power_w` applies. Timing as the
//! [`Inverter`](super::converter): book the held powers over `e`, recompute, emit the outputs
//! that changed at the same instant.

use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};

use super::held::{Emitted, HeldFlows};
use crate::powertrain::block::{
    Block, BlockError, BlockType, BuildContext, Need, Probe, Quantity, Wiring,
};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::{ElectricMachine, MachineError, TorqueLimit};
use crate::powertrain::physics::map::EfficiencyMap;
use crate::powertrain::signal::{Msg, POWER_W, SPEED_MPS};
use crate::powertrain::vehicle::Vehicle;

/// Motor parameters. RON:
/// `(max_power_w: 150000.0, efficiency: Map(x: [0.0, 0.4, 1.0], eff: [0.85, 0.94, 0.92]))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// Rated mechanical power `P_max` \[W\], > 0: the clamp in both directions.
    pub max_power_w: f64,
    /// Efficiency over the mechanical output fraction `P_shaft/P_max` [-].
    pub efficiency: EfficiencyMap,
    /// Regeneration efficiency [-] in (0, 1] (default: the map at zero load, FASTSim 3.1).
    #[serde(default)]
    pub regen_efficiency: Option<f64>,
    /// Peak torque through a fixed gear (default none: power limit only).
    #[serde(default)]
    pub torque_limit: Option<TorqueLimit>,
    /// Speed \[m/s\] below which the torque limit is evaluated at this speed, > 0 (default 0.1,
    /// the Wheels' `v_min_mps`).
    #[serde(default = "default_min_speed")]
    pub min_speed_mps: f64,
}

fn default_min_speed() -> f64 {
    0.1
}

impl MotorParams {
    /// The machine model.
    pub fn machine(&self) -> ElectricMachine {
        ElectricMachine {
            max_power_w: self.max_power_w,
            efficiency: self.efficiency.clone(),
            regen_efficiency: self.regen_efficiency,
            torque_limit: self.torque_limit.clone(),
        }
    }
    /// Checks `max_power_w > 0` and `regen_efficiency ∈ (0, 1]`, naming the field (the map is
    /// checked when deserialised).
    pub fn validate(&self) -> Result<(), MachineError> {
        let v = self.min_speed_mps;
        if !(v.is_finite() && v > 0.0) {
            return Err(MachineError::Invalid {
                field: "min_speed_mps",
                value: v,
                requirement: "a finite number > 0".into(),
            });
        }
        self.machine().validate()
    }
}

/// The Motor block; see the module docs.
#[derive(Clone, Debug)]
pub struct Motor {
    machine: ElectricMachine,
    min_speed_mps: f64,
    /// Last vehicle speed received \[m/s\] (none yet: no torque clamp).
    speed_mps: Option<f64>,
    request_w: f64,
    /// `[shaft, elec]` powers held (the current outputs) and energies booked.
    flows: HeldFlows<2>,
    /// Outputs emitted \[W\]: `[shaft, elec]`.
    emitted: Emitted<2>,
}

block_ports!(Motor {
    inputs: [
        /// Input `request_w`: requested shaft power \[W\] (negative: regenerate).
        REQUEST_W: "request_w", POWER_W, Need::Required;
        /// Input `speed_mps`: vehicle speed \[m/s\] (optional; used by the torque limit).
        SPEED_MPS_IN: "speed_mps", SPEED_MPS;
    ]
    outputs: [
        /// Output `shaft_w`: shaft power delivered \[W\].
        SHAFT_W: "shaft_w", POWER_W, crate::devs::Arity::One;
        /// Output `elec_w`: electrical power drawn \[W\] (negative: regenerating).
        ELEC_W: "elec_w", POWER_W, crate::devs::Arity::One;
    ]
});

impl Motor {
    /// A validated motor at rest.
    pub fn new(params: MotorParams) -> Result<Motor, MachineError> {
        params.validate()?;
        Ok(Motor {
            machine: params.machine(),
            min_speed_mps: params.min_speed_mps,
            speed_mps: None,
            request_w: 0.0,
            flows: HeldFlows::default(),
            emitted: Emitted::default(),
        })
    }
    /// The machine model.
    pub fn machine(&self) -> &ElectricMachine {
        &self.machine
    }
    /// Delivered shaft power \[W\].
    pub fn shaft_w(&self) -> f64 {
        self.flows.power_w()[0]
    }
    /// Electrical power \[W\].
    pub fn elec_w(&self) -> f64 {
        self.flows.power_w()[1]
    }
    /// Whether the held request exceeds `±P_max`.
    pub fn limited(&self) -> bool {
        self.request_w != self.flows.power_w()[0]
    }
    /// `(shaft energy, electrical energy)` up to `t` \[J\].
    pub fn energies_j(&self, t: Time) -> (f64, f64) {
        let [shaft, elec] = self.flows.energy_at(t);
        (shaft, elec)
    }
}

impl Atomic for Motor {
    type Msg = Msg;
    /// A zero-delay responder: answered within the step of its input.
    fn combinational(&self) -> bool {
        true
    }
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        self.emitted.ta(self.flows.power_w())
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted.record(self.flows.power_w());
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.flows.elapse(e);
        if let Some(v) = bag.on(Self::SPEED_MPS_IN).filter_map(Msg::value).last() {
            self.speed_mps = Some(v.max(self.min_speed_mps));
        }
        if let Some(v) = bag.on(Self::REQUEST_W).filter_map(Msg::value).last() {
            self.request_w = v;
        }
        let shaft = self
            .machine
            .clamp_mech_power(self.request_w, self.speed_mps)
            .power_w;
        self.flows
            .set([shaft, self.machine.electrical_power_for_mech(shaft)]);
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        self.emitted
            .send_changed(self.flows.power_w(), [Self::SHAFT_W, Self::ELEC_W], out);
    }
}

impl Block for Motor {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let (shaft, elec) = self.energies_j(t);
        ledger.motor_loss += elec - shaft;
    }
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        out.column("request_w", self.request_w);
        out.column("shaft_w", self.shaft_w());
        out.quantity(Quantity::MotorPower, self.shaft_w());
        out.column("elec_w", self.elec_w());
    }
    /// Both powers are flows: the shaft power must drive something, the electrical power
    /// come from somewhere.
    fn check_wiring(&self, w: &Wiring<'_>) -> Result<(), String> {
        w.require_receiver("shaft_w", "the shaft power")?;
        w.require_receiver("elec_w", "the electrical power drawn")
    }
}

impl BlockType for Motor {
    const NAME: &'static str = "Motor";
    type Params = MotorParams;
    fn validate(params: &MotorParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    fn describe(params: &MotorParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.motor, || params.machine());
        Vehicle::offer_named(&mut vehicle.machines, params.machine());
    }
    fn build(params: &MotorParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Motor::new(params.clone()).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::rig::{on, rel, t, Rig, LEDGER_TOL};
    use super::*;

    fn params() -> MotorParams {
        ron::from_str(
            "(max_power_w: 50000.0, efficiency: Map(x: [0.0, 0.4, 1.0], eff: [0.85, 0.95, 0.9]))",
        )
        .unwrap()
    }

    #[test]
    fn motoring_regen_clamp_and_ledger() {
        let m = Motor::new(params()).unwrap();
        let machine = m.machine().clone();
        let mut r = Rig::new(m);
        r.value(0.0, "request_w", 20_000.0) // 40 %: η = 0.95
            .value(2.0, "request_w", 80_000.0) // clamped to 50 kW, η = 0.9
            .value(3.0, "request_w", -10_000.0) // regen at η(0) = 0.85
            .value(7.0, "request_w", -10_000.0) // unchanged
            .value(8.0, "request_w", 0.0)
            .run_until(12.0);
        let outs = r.outputs();
        let shaft = on(&outs, "shaft_w");
        let elec = on(&outs, "elec_w");
        assert_eq!(
            shaft,
            vec![(0.0, 20e3), (2.0, 50e3), (3.0, -10e3), (8.0, 0.0)]
        );
        assert_eq!(elec.len(), 4);
        assert!(rel(elec[0].1, 20e3 / 0.95) < 1e-12);
        assert!(rel(elec[1].1, 50e3 / 0.9) < 1e-12);
        assert!(rel(elec[2].1, -8500.0) < 1e-12);
        assert_eq!(elec[3], (8.0, 0.0));
        // Ledger: elec energy − shaft energy = motor loss booked.
        let l = r.ledger::<Motor>(12.0);
        let (es, ee) = r.block::<Motor>().energies_j(t(12.0));
        assert!(rel(ee - es, l.motor_loss) < LEDGER_TOL);
        let expected = 2.0 * machine.loss_w(20e3) + machine.loss_w(50e3) + 5.0 * 1500.0;
        assert!(rel(l.motor_loss, expected) < LEDGER_TOL, "{}", l.motor_loss);
        assert!(rel(es, 2.0 * 20e3 + 50e3 - 5.0 * 10e3) < LEDGER_TOL);
        assert_eq!(r.quantity::<Motor>(12.0, Quantity::MotorPower), Some(0.0));
        assert_eq!(r.quantity::<Motor>(12.0, Quantity::Soc), None);
    }

    #[test]
    fn explicit_regen_efficiency_and_extrapolation() {
        let mut p = params();
        p.regen_efficiency = Some(0.9);
        let mut r = Rig::new(Motor::new(p).unwrap());
        r.value(1.0, "request_w", -1000.0).run_until(1.0);
        assert!(r.block::<Motor>().elec_w() == -900.0);
        // 100 W loss for 4 s after the last transition.
        assert!(rel(r.ledger::<Motor>(5.0).motor_loss, 400.0) < LEDGER_TOL);
        assert_eq!(r.probe::<Motor>(5.0, "shaft_w"), -1000.0);
    }

    #[test]
    fn torque_limit_clamps_by_speed_in_both_directions() {
        let mut p = params();
        // F_max = 200 N·m · 8 / 0.3 m = 5333.3 N.
        p.torque_limit = Some(TorqueLimit {
            max_torque_nm: 200.0,
            wheel_radius_m: 0.3,
            gear_ratio: 8.0,
        });
        let f_max = 200.0 * 8.0 / 0.3;
        let mut r = Rig::new(Motor::new(p).unwrap());
        r.value(0.0, "request_w", 40_000.0) // no speed yet: power limit only
            .value(1.0, "speed_mps", 5.0) // 26.7 kW torque limit
            .value(2.0, "request_w", -40_000.0)
            .value(3.0, "speed_mps", 0.0) // evaluated at min_speed_mps = 0.1
            .value(4.0, "speed_mps", 20.0) // 106.7 kW: the 50 kW power limit binds
            .run_until(5.0);
        let shaft = on(&r.outputs(), "shaft_w");
        assert_eq!(shaft[0], (0.0, 40e3));
        assert!(rel(shaft[1].1, f_max * 5.0) < 1e-12 && shaft[1].0 == 1.0);
        assert!(rel(shaft[2].1, -f_max * 5.0) < 1e-12);
        assert!(rel(shaft[3].1, -f_max * 0.1) < 1e-12);
        assert_eq!(shaft[4], (4.0, -40e3));
        assert!(!r.block::<Motor>().limited());
        let l = r.ledger::<Motor>(5.0);
        let (es, ee) = r.block::<Motor>().energies_j(t(5.0));
        assert!(rel(ee - es, l.motor_loss) < LEDGER_TOL);
    }

    #[test]
    fn bad_params_name_the_field() {
        let mut p = params();
        p.max_power_w = 0.0;
        assert!(matches!(
            Motor::new(p).unwrap_err(),
            MachineError::Invalid {
                field: "max_power_w",
                ..
            }
        ));
        let mut p = params();
        p.regen_efficiency = Some(0.0);
        assert!(matches!(
            Motor::new(p).unwrap_err(),
            MachineError::Invalid {
                field: "regen_efficiency",
                ..
            }
        ));
        assert!(ron::from_str::<MotorParams>(
            "(max_power_w: 1.0, efficiency: Constant(0.9), torque: 3.0)"
        )
        .is_err());
        assert!(
            ron::from_str::<MotorParams>("(max_power_w: 1.0, efficiency: Constant(1.5))").is_err()
        );
    }
}
