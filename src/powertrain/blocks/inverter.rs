//! The Inverter block: a zero-delay fixed-efficiency DC/AC converter, both directions.
//!
//! Ports (docs/POWERTRAIN.md): → `ac_w` (power_w, the AC power the motor draws, negative when
//! it regenerates); ← `dc_w` (power_w, the DC power drawn from the bus):
//! `P_dc = P_ac/η` when `P_ac ≥ 0`, `P_dc = P_ac·η` when `P_ac < 0`
//! ([`Converter::input_for_output`]). Books `inverter_loss = ∫(P_dc − P_ac) dt` (≥ 0).
//!
//! Timing: on an input at `t` the block books `rate × e` of the previous (held) powers, then
//! computes the new output; if it differs from the last one emitted, `σ = 0` and `λ` emits it at
//! the same instant, after which the block is passive again.

use crate::devs::{Atomic, Bag, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Time};

use super::held::Conversion;
use crate::powertrain::block::Block;
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::{Converter, MachineError};
use crate::powertrain::signal::{port, Msg, POWER_W};

/// Inverter parameters, a [`Converter`] (one-way efficiency η [-] in (0, 1], applied in both
/// directions). RON: `(efficiency: 0.95)`.
pub type InverterParams = Converter;

/// Input `ac_w`.
pub const AC_W: InPort = InPort(0);
/// Output `dc_w`.
pub const DC_W: OutPort = OutPort(0);
static INPUTS: [PortDecl; 1] = [port("ac_w", POWER_W)];
static OUTPUTS: [PortDecl; 1] = [port("dc_w", POWER_W)];

/// The Inverter block; see the module docs.
#[derive(Clone, Debug)]
pub struct Inverter {
    conv: Converter,
    /// Input: AC power; output: DC power.
    core: Conversion,
}

impl Inverter {
    /// A validated inverter at rest (`ac_w = 0`).
    pub fn new(params: InverterParams) -> Result<Inverter, MachineError> {
        params.validate()?;
        Ok(Inverter {
            conv: params,
            core: Conversion::default(),
        })
    }

    /// Held AC power [W].
    pub fn ac_w(&self) -> f64 {
        self.core.input_w()
    }
    /// Current DC power [W].
    pub fn dc_w(&self) -> f64 {
        self.core.output_w()
    }
    /// `(AC energy, DC energy)` passed up to `t` [J].
    pub fn energies_j(&self, t: Time) -> (f64, f64) {
        self.core.energies_j(t)
    }
}

impl Atomic for Inverter {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        &INPUTS
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUTPUTS
    }
    fn ta(&self) -> Duration {
        self.core.ta()
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.core.emitted();
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        let v = bag.on(AC_W).filter_map(Msg::value).last();
        let conv = &self.conv;
        self.core.input(e, v, |p| conv.input_for_output(p));
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        out.send(DC_W, Msg::Value(self.dc_w()));
    }
}

impl Block for Inverter {
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let (ac, dc) = self.energies_j(t);
        ledger.inverter_loss += dc - ac;
    }
    fn probe(&self, _t: Time, out: &mut Vec<(&'static str, f64)>) {
        out.push(("ac_w", self.ac_w()));
        out.push(("dc_w", self.dc_w()));
    }
}

/// A test rig shared by the block tests: one block inside a root coupled model whose ports
/// mirror the block's, with root inputs injected and root outputs recorded.
#[cfg(test)]
pub(crate) mod rig {
    use crate::devs::{Coupled, ModelId, Simulation, Time};
    use crate::powertrain::{Block, Ledger, Msg};

    /// Relative tolerance of ledgers of piecewise-constant powers: rounding only.
    pub const LEDGER_TOL: f64 = 1e-9;

    pub struct Rig {
        pub sim: Simulation<Msg>,
        pub id: ModelId,
        outputs: Vec<String>,
    }

    pub fn t(secs: f64) -> Time {
        Time::from_secs(secs).unwrap()
    }

    impl Rig {
        pub fn new<B: Block>(block: B) -> Rig {
            let ins: Vec<_> = block.input_ports().to_vec();
            let outs: Vec<_> = block.output_ports().to_vec();
            let mut top = Coupled::new("top");
            for p in &ins {
                top.add_input_port(p.clone());
            }
            for p in &outs {
                top.add_output_port(p.clone());
            }
            top.add_atomic("b", block);
            for p in &ins {
                top.connect(p.name.to_string(), format!("b.{}", p.name));
            }
            for p in &outs {
                top.connect(format!("b.{}", p.name), p.name.to_string());
            }
            let mut sim = Simulation::new(top).unwrap();
            sim.record_outputs(true);
            let id = sim.find_model("top.b").unwrap();
            Rig {
                sim,
                id,
                outputs: outs.iter().map(|p| p.name.to_string()).collect(),
            }
        }
        pub fn inject(&mut self, secs: f64, port: &str, msg: Msg) -> &mut Self {
            self.sim.inject_named(t(secs), port, msg).unwrap();
            self
        }
        pub fn value(&mut self, secs: f64, port: &str, v: f64) -> &mut Self {
            self.inject(secs, port, Msg::Value(v))
        }
        pub fn run_until(&mut self, secs: f64) -> &mut Self {
            self.sim.run_until(t(secs)).unwrap();
            self
        }
        /// Recorded outputs since the last call: `(t [s], port name, message)`.
        pub fn outputs(&mut self) -> Vec<(f64, String, Msg)> {
            self.sim
                .take_outputs()
                .into_iter()
                .map(|o| {
                    (
                        o.time.as_secs(),
                        self.outputs[o.port as usize].clone(),
                        o.value,
                    )
                })
                .collect()
        }
        pub fn block<B: Block>(&self) -> &B {
            self.sim.model::<B>(self.id).unwrap()
        }
        pub fn ledger<B: Block>(&self, secs: f64) -> Ledger {
            let mut l = Ledger::default();
            self.block::<B>().ledger(t(secs), &mut l);
            l
        }
        pub fn probe<B: Block>(&self, secs: f64, name: &str) -> f64 {
            let mut v = Vec::new();
            self.block::<B>().probe(t(secs), &mut v);
            v.into_iter().find(|(n, _)| *n == name).unwrap().1
        }
    }

    /// Values emitted on `port`: `(t [s], value)`.
    pub fn on(outs: &[(f64, String, Msg)], port: &str) -> Vec<(f64, f64)> {
        outs.iter()
            .filter(|(_, p, _)| p == port)
            .filter_map(|(t, _, m)| m.value().map(|v| (*t, v)))
            .collect()
    }

    pub fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
    }
}

#[cfg(test)]
mod tests {
    use super::rig::{on, rel, Rig, LEDGER_TOL};
    use super::*;

    #[test]
    fn converts_both_ways_emits_on_change_and_books_loss() {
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
        // Extrapolation between events and the closure dc − ac = loss.
        let l = r.ledger::<Inverter>(10.0);
        let (ac, dcj) = r.block::<Inverter>().energies_j(rig::t(10.0));
        assert!(rel(dcj - ac, l.inverter_loss) < LEDGER_TOL);
        assert!(rel(ac, 9500.0 * 3.0 - 2000.0 * 2.5) < LEDGER_TOL);
    }

    #[test]
    fn ledger_extrapolates_after_last_transition() {
        let mut r = Rig::new(Inverter::new(InverterParams { efficiency: 0.9 }).unwrap());
        r.value(0.0, "ac_w", 900.0).run_until(0.0);
        let l = r.ledger::<Inverter>(5.0);
        assert!(rel(l.inverter_loss, 100.0 * 5.0) < LEDGER_TOL);
        assert_eq!(r.probe::<Inverter>(5.0, "dc_w"), 1000.0);
    }

    #[test]
    fn bad_params_name_the_field() {
        let e = Inverter::new(InverterParams { efficiency: 1.2 }).unwrap_err();
        assert!(matches!(
            e,
            MachineError::Invalid {
                field: "efficiency",
                ..
            }
        ));
        assert!(ron::from_str::<InverterParams>("(eta: 0.9)").is_err());
        let p: InverterParams = ron::from_str("(efficiency: 0.97)").unwrap();
        assert_eq!(p.efficiency, 0.97);
    }
}
