//! The Generator block: a zero-delay fixed-efficiency mechanical-to-electrical converter.
//!
//! Ports (docs/POWERTRAIN.md): → `shaft_w` (power_w, the engine's shaft power into the
//! generator); ← `elec_w` (power_w, electrical power fed to the bus): `P_elec = η·P_shaft` for
//! `P_shaft ≥ 0` (and `P_shaft/η` for a negative shaft power, motoring the engine:
//! [`Converter::output_for_input`]). Books `generator_loss = ∫(P_shaft − P_elec) dt` (≥ 0).
//! Timing as the [`Inverter`](super::inverter) (both are a [`Conversion`]).

use crate::devs::{Atomic, Bag, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Time};

use super::held::Conversion;
use crate::powertrain::block::Block;
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::{Converter, MachineError};
use crate::powertrain::signal::{port, Msg, POWER_W};

/// Generator parameters, a [`Converter`]. RON: `(efficiency: 0.93)`.
pub type GeneratorParams = Converter;

/// Input `shaft_w`.
pub const SHAFT_W: InPort = InPort(0);
/// Output `elec_w`.
pub const ELEC_W: OutPort = OutPort(0);
static INPUTS: [PortDecl; 1] = [port("shaft_w", POWER_W)];
static OUTPUTS: [PortDecl; 1] = [port("elec_w", POWER_W)];

/// The Generator block; see the module docs.
#[derive(Clone, Debug)]
pub struct Generator {
    conv: Converter,
    /// Input: shaft power; output: electrical power.
    core: Conversion,
}

impl Generator {
    /// A validated generator at rest.
    pub fn new(params: GeneratorParams) -> Result<Generator, MachineError> {
        params.validate()?;
        Ok(Generator {
            conv: params,
            core: Conversion::default(),
        })
    }
    /// Held shaft power \[W\].
    pub fn shaft_w(&self) -> f64 {
        self.core.input_w()
    }
    /// Electrical output \[W\].
    pub fn elec_w(&self) -> f64 {
        self.core.output_w()
    }
    /// `(shaft energy, electrical energy)` up to `t` \[J\].
    pub fn energies_j(&self, t: Time) -> (f64, f64) {
        self.core.energies_j(t)
    }
}

impl Atomic for Generator {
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
        let v = bag.on(SHAFT_W).filter_map(Msg::value).last();
        let conv = &self.conv;
        self.core.input(e, v, |p| conv.output_for_input(p));
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        out.send(ELEC_W, Msg::Value(self.elec_w()));
    }
}

impl Block for Generator {
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let (shaft, elec) = self.energies_j(t);
        ledger.generator_loss += shaft - elec;
    }
    fn probe(&self, _t: Time, out: &mut Vec<(&'static str, f64)>) {
        out.push(("shaft_w", self.shaft_w()));
        out.push(("elec_w", self.elec_w()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::powertrain::blocks::inverter::rig::{on, rel, t, Rig, LEDGER_TOL};

    #[test]
    fn converts_and_books_loss() {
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
    }

    #[test]
    fn bad_params_name_the_field() {
        assert!(matches!(
            Generator::new(GeneratorParams { efficiency: -0.1 }).unwrap_err(),
            MachineError::Invalid {
                field: "efficiency",
                ..
            }
        ));
        assert!(ron::from_str::<GeneratorParams>("(efficiency: 0.9, x: 1.0)").is_err());
    }
}
