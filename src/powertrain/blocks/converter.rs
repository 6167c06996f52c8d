//! The Inverter and the Generator: one zero-delay fixed-efficiency converter block in two
//! roles, [`ConverterBlock<R>`] with `R` = [`InverterRole`] or [`GeneratorRole`].
//!
//! * **Inverter** (RON `Inverter((efficiency: 0.95))`): → `ac_w` (power_w, the AC power the
//!   motor draws, negative when it regenerates); ← `dc_w` (power_w, the DC power drawn from
//!   the bus): `P_dc = P_ac/η` when `P_ac ≥ 0`, `P_dc = P_ac·η` when `P_ac < 0`
//!   ([`Converter::input_for_output`]). Books `inverter_loss = ∫(P_dc − P_ac) dt` (≥ 0).
//! * **Generator** (RON `Generator((efficiency: 0.93))`): → `shaft_w` (power_w, the engine's
//!   shaft power into the generator); ← `elec_w` (power_w, electrical power fed to the bus):
//!   `P_elec = η·P_shaft` for `P_shaft ≥ 0` (and `P_shaft/η` for a negative shaft power,
//!   motoring the engine: [`Converter::output_for_input`]). Books
//!   `generator_loss = ∫(P_shaft − P_elec) dt` (≥ 0).
//!
//! Timing: on an input at `t` the block books `rate × e` of the previous (held) powers, then
//! computes the new output; if it differs from the last one emitted, `σ = 0` and `λ` emits it at
//! the same instant, after which the block is passive again.

use std::marker::PhantomData;

use crate::block_ports;
use crate::devs::{Atomic, Bag, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Time};
use crate::powertrain::block::{
    Block, BlockError, BlockType, BuildContext, Need, Ports, Probe, Wiring,
};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::{Converter, MachineError};
use crate::powertrain::signal::{Msg, POWER_W};
use crate::powertrain::vehicle::Vehicle;

use super::held::{Emitted, HeldFlows};

/// Inverter parameters, a [`Converter`] (one-way efficiency η [-] in (0, 1], applied in both
/// directions). RON: `(efficiency: 0.95)`.
pub type InverterParams = Converter;

/// Generator parameters, a [`Converter`]. RON: `(efficiency: 0.93)`.
pub type GeneratorParams = Converter;

/// What distinguishes the two converters: ports, direction of the conversion, the ledger entry
/// and what they tell the other blocks.
pub trait Role: Send + Sync + 'static {
    /// The block's RON name.
    const NAME: &'static str;
    /// Series column names of the held input and output powers.
    const COLUMNS: [&'static str; 2];
    /// The ports: one input (index 0), one output (index 0).
    fn ports() -> &'static Ports;
    /// The output power \[W\] for an input power \[W\].
    fn convert(c: &Converter, input_w: f64) -> f64;
    /// Books the energies carried in and out \[J\] as this converter's loss.
    fn book(ledger: &mut Ledger, input_j: f64, output_j: f64);
    /// Offers the converter to the other blocks.
    fn describe(c: &Converter, vehicle: &mut Vehicle);
}

/// The Inverter's role: AC power in, DC power out (the power the bus supplies).
#[derive(Debug)]
pub struct InverterRole;

block_ports!(InverterRole {
    inputs: [
        /// Input `ac_w`: the AC power the motor draws \[W\].
        AC_W: "ac_w", POWER_W, Need::Required;
    ]
    outputs: [
        /// Output `dc_w`: the DC power drawn from the bus \[W\].
        DC_W: "dc_w", POWER_W, crate::devs::Arity::One;
    ]
});

impl Role for InverterRole {
    const NAME: &'static str = "Inverter";
    const COLUMNS: [&'static str; 2] = ["ac_w", "dc_w"];
    fn ports() -> &'static Ports {
        &Self::PORTS
    }
    fn convert(c: &Converter, ac_w: f64) -> f64 {
        c.input_for_output(ac_w)
    }
    fn book(ledger: &mut Ledger, ac_j: f64, dc_j: f64) {
        ledger.inverter_loss += dc_j - ac_j;
    }
    fn describe(c: &Converter, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.inverter, || c.clone());
    }
}

/// The Generator's role: shaft power in, electrical power out.
#[derive(Debug)]
pub struct GeneratorRole;

block_ports!(GeneratorRole {
    inputs: [
        /// Input `shaft_w`: the engine's shaft power \[W\].
        SHAFT_W: "shaft_w", POWER_W, Need::Required;
    ]
    outputs: [
        /// Output `elec_w`: the electrical power fed to the bus \[W\].
        ELEC_W: "elec_w", POWER_W, crate::devs::Arity::One;
    ]
});

impl Role for GeneratorRole {
    const NAME: &'static str = "Generator";
    const COLUMNS: [&'static str; 2] = ["shaft_w", "elec_w"];
    fn ports() -> &'static Ports {
        &Self::PORTS
    }
    fn convert(c: &Converter, shaft_w: f64) -> f64 {
        c.output_for_input(shaft_w)
    }
    fn book(ledger: &mut Ledger, shaft_j: f64, elec_j: f64) {
        ledger.generator_loss += shaft_j - elec_j;
    }
    fn describe(c: &Converter, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.generator, || c.clone());
    }
}

/// The Inverter block.
pub type Inverter = ConverterBlock<InverterRole>;
/// The Generator block.
pub type Generator = ConverterBlock<GeneratorRole>;

/// A one-input, one-output zero-delay converter in role `R`; see the module docs.
#[derive(Debug)]
pub struct ConverterBlock<R> {
    conv: Converter,
    /// The held `[input, output]` powers and their energies.
    flows: HeldFlows<2>,
    /// Output emitted \[W\].
    emitted: Emitted<1>,
    role: PhantomData<R>,
}

impl<R> Clone for ConverterBlock<R> {
    fn clone(&self) -> Self {
        ConverterBlock {
            conv: self.conv.clone(),
            flows: self.flows,
            emitted: self.emitted,
            role: PhantomData,
        }
    }
}

const INPUT: InPort = InPort(0);
const OUTPUT: OutPort = OutPort(0);

impl<R: Role> ConverterBlock<R> {
    /// A validated converter at rest (input 0).
    pub fn new(params: Converter) -> Result<Self, MachineError> {
        params.validate()?;
        Ok(ConverterBlock {
            conv: params,
            flows: HeldFlows::default(),
            emitted: Emitted::default(),
            role: PhantomData,
        })
    }
    /// Held input power \[W\] (the Inverter's AC, the Generator's shaft power).
    pub fn input_w(&self) -> f64 {
        self.flows.power_w()[0]
    }
    /// Current output power \[W\] (the Inverter's DC, the Generator's electrical power).
    pub fn output_w(&self) -> f64 {
        self.flows.power_w()[1]
    }
    /// `(input energy, output energy)` passed up to `t` \[J\].
    pub fn energies_j(&self, t: Time) -> (f64, f64) {
        let [i, o] = self.flows.energy_at(t);
        (i, o)
    }
}

impl Inverter {
    /// Input `ac_w`.
    pub const AC_W: InPort = InverterRole::AC_W;
    /// Output `dc_w`.
    pub const DC_W: OutPort = InverterRole::DC_W;
    /// The Inverter's ports.
    pub const PORTS: Ports = InverterRole::PORTS;

    /// Held AC power \[W\].
    pub fn ac_w(&self) -> f64 {
        self.input_w()
    }
    /// Current DC power \[W\].
    pub fn dc_w(&self) -> f64 {
        self.output_w()
    }
}

impl Generator {
    /// Input `shaft_w`.
    pub const SHAFT_W: InPort = GeneratorRole::SHAFT_W;
    /// Output `elec_w`.
    pub const ELEC_W: OutPort = GeneratorRole::ELEC_W;
    /// The Generator's ports.
    pub const PORTS: Ports = GeneratorRole::PORTS;

    /// Held shaft power \[W\].
    pub fn shaft_w(&self) -> f64 {
        self.input_w()
    }
    /// Electrical output \[W\].
    pub fn elec_w(&self) -> f64 {
        self.output_w()
    }
}

impl<R: Role> Atomic for ConverterBlock<R> {
    type Msg = Msg;
    /// A zero-delay responder: answered within the step of its input.
    fn combinational(&self) -> bool {
        true
    }
    fn input_ports(&self) -> &[PortDecl] {
        R::ports().inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        R::ports().outputs
    }
    fn ta(&self) -> Duration {
        self.emitted.ta([self.output_w()])
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted.record([self.output_w()]);
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.flows.elapse(e);
        if let Some(v) = bag.on(INPUT).filter_map(Msg::value).last() {
            self.flows.set([v, R::convert(&self.conv, v)]);
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        self.emitted.send_changed([self.output_w()], [OUTPUT], out);
    }
}

impl<R: Role> Block for ConverterBlock<R> {
    fn input_needs(&self) -> &[Need] {
        R::ports().needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let (i, o) = self.energies_j(t);
        R::book(ledger, i, o);
    }
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        out.column(R::COLUMNS[0], self.input_w());
        out.column(R::COLUMNS[1], self.output_w());
    }
    /// The converted power is a flow: it must reach a receiver.
    fn check_wiring(&self, w: &Wiring<'_>) -> Result<(), String> {
        let out = &R::ports().outputs[0].name;
        w.require_receiver(out, "the converted power")
    }
}

impl<R: Role> BlockType for ConverterBlock<R> {
    const NAME: &'static str = R::NAME;
    type Params = Converter;
    fn validate(params: &Converter) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    fn describe(params: &Converter, vehicle: &mut Vehicle) {
        R::describe(params, vehicle);
    }
    fn build(params: &Converter, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Self::new(params.clone()).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::rig::{on, rel, t, Rig, LEDGER_TOL};
    use super::*;

    #[test]
    fn inverter_converts_both_ways_emits_on_change_and_books_loss() {
        let inv = Inverter::new(InverterParams { efficiency: 0.95 }).unwrap();
        let mut r = Rig::new(inv);
        r.value(1.0, "ac_w", 9500.0)
            .value(3.0, "ac_w", 9500.0) // unchanged: no output
            .value(4.0, "ac_w", -2000.0)
            .value(6.5, "ac_w", 0.0)
            .run_until(10.0);
        let outs = r.outputs();
        let dc = on(&outs, "dc_w");
        assert_eq!(dc.len(), 3, "{dc:?}");
        assert_eq!(dc[0].0, 1.0);
        assert!(rel(dc[0].1, 10_000.0) < 1e-12);
        assert_eq!(dc[1].0, 4.0);
        assert!(rel(dc[1].1, -1900.0) < 1e-12);
        assert_eq!(dc[2], (6.5, 0.0));
        // Loss: 500 W for 3 s, 100 W for 2.5 s.
        let l = r.ledger::<Inverter>(10.0);
        assert!(rel(l.inverter_loss, 500.0 * 3.0 + 100.0 * 2.5) < LEDGER_TOL);
        assert_eq!(l.generator_loss, 0.0);
        // Extrapolation between events and the closure dc − ac = loss.
        let (ac, dcj) = r.block::<Inverter>().energies_j(t(10.0));
        assert!(rel(dcj - ac, l.inverter_loss) < LEDGER_TOL);
        assert!(rel(ac, 9500.0 * 3.0 - 2000.0 * 2.5) < LEDGER_TOL);
    }

    #[test]
    fn inverter_ledger_extrapolates_after_last_transition() {
        let mut r = Rig::new(Inverter::new(InverterParams { efficiency: 0.9 }).unwrap());
        r.value(0.0, "ac_w", 900.0).run_until(0.0);
        let l = r.ledger::<Inverter>(5.0);
        assert!(rel(l.inverter_loss, 100.0 * 5.0) < LEDGER_TOL);
        assert_eq!(r.probe::<Inverter>(5.0, "dc_w"), 1000.0);
        assert_eq!(r.block::<Inverter>().ac_w(), 900.0);
    }

    #[test]
    fn generator_converts_and_books_loss() {
        let mut r = Rig::new(Generator::new(GeneratorParams { efficiency: 0.9 }).unwrap());
        r.value(0.5, "shaft_w", 30_000.0)
            .value(10.5, "shaft_w", 30_000.0)
            .value(20.5, "shaft_w", 10_000.0)
            .run_until(30.0);
        let outs = r.outputs();
        let elec = on(&outs, "elec_w");
        assert_eq!(elec.len(), 2);
        assert_eq!(elec[0].0, 0.5);
        assert!(rel(elec[0].1, 27_000.0) < 1e-12);
        assert!(rel(elec[1].1, 9_000.0) < 1e-12);
        let l = r.ledger::<Generator>(30.0);
        let (s, e) = r.block::<Generator>().energies_j(t(30.0));
        assert!(rel(s - e, l.generator_loss) < LEDGER_TOL);
        assert!(rel(l.generator_loss, 3000.0 * 20.0 + 1000.0 * 9.5) < LEDGER_TOL);
        assert_eq!(l.inverter_loss, 0.0);
        assert_eq!(r.probe::<Generator>(30.0, "shaft_w"), 10_000.0);
        assert_eq!(r.block::<Generator>().elec_w(), 9_000.0);
    }

    #[test]
    fn the_roles_differ_in_ports_kind_and_facts() {
        assert_eq!(Inverter::NAME, "Inverter");
        assert_eq!(Generator::NAME, "Generator");
        assert_eq!(InverterRole::PORTS.inputs[0].name, "ac_w");
        assert_eq!(GeneratorRole::PORTS.outputs[0].name, "elec_w");
        assert_eq!(InverterRole::AC_W, INPUT);
        assert_eq!(GeneratorRole::ELEC_W, OUTPUT);
        assert_eq!((Inverter::AC_W, Inverter::DC_W), (INPUT, OUTPUT));
        assert_eq!((Generator::SHAFT_W, Generator::ELEC_W), (INPUT, OUTPUT));
        assert_eq!(Generator::PORTS.inputs[0].name, "shaft_w");
        let c = Converter { efficiency: 0.9 };
        let mut v = Vehicle::default();
        Generator::describe(&c, &mut v);
        assert!(v.inverter.is_none() && v.generator == Some(c.clone()));
        Inverter::describe(&Converter { efficiency: 0.5 }, &mut v);
        Inverter::describe(&Converter { efficiency: 0.7 }, &mut v);
        assert_eq!(
            v.inverter,
            Some(Converter { efficiency: 0.5 }),
            "first offer wins"
        );
    }

    #[test]
    fn bad_params_name_the_field() {
        for e in [
            Inverter::new(InverterParams { efficiency: 1.2 }).unwrap_err(),
            Generator::new(GeneratorParams { efficiency: -0.1 }).unwrap_err(),
        ] {
            assert!(matches!(
                e,
                MachineError::Invalid {
                    field: "efficiency",
                    ..
                }
            ));
        }
        assert!(ron::from_str::<InverterParams>("(eta: 0.9)").is_err());
        assert!(ron::from_str::<GeneratorParams>("(efficiency: 0.9, x: 1.0)").is_err());
        let p: InverterParams = ron::from_str("(efficiency: 0.97)").unwrap();
        assert_eq!(p.efficiency, 0.97);
    }
}
