//! The DC/DC converter: a zero-delay block between a bus terminal and a battery pack, with a
//! rated power and an efficiency map ([`DcDcConverter`]).
//!
//! RON: `("dcdc", DcDc((max_power_w: 60000.0, efficiency: Map(x: [0.0, 0.5, 1.0],
//! eff: [0.92, 0.98, 0.97]))))`. Ports:
//!
//! * → `request_w` (power_w, required): the bus-side power asked for (positive: the pack
//!   discharges into the bus) — from a bus's `{pack}_w`;
//! * → `pack_max_discharge_w`, `pack_max_charge_w` (power_w, optional, ∞ until received): the
//!   pack's limits, from the pack's `max_discharge_w`, `max_charge_w`;
//! * ← `pack_w` (power_w, one receiver): the pack-side power, to the pack's `load_w`;
//! * ← `max_discharge_w`, `max_charge_w` (power_w): the limits on the bus side (the pack's
//!   through the efficiency, and the rating), to the bus's `{pack}_max_…` inputs.
//!
//! The bus-side power is the request clamped to `±max_power_w`; the pack draws
//! `P_bus/η(|P_bus|/P_max)` (or takes `|P_bus|·η` charging). Books `dcdc_loss = ∫(P_pack −
//! P_bus) dt` ≥ 0 and, for a request beyond the rating, `unserved = ∫(request − P_bus) dt`.

use crate::block_ports;
use crate::devs::{Arity, Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Wiring};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::{DcDcConverter, MachineError};
use crate::powertrain::signal::{Msg, POWER_W};
use crate::powertrain::vehicle::Vehicle;

use super::held::{Emitted, HeldFlows};

/// DC/DC parameters, a [`DcDcConverter`]. RON: `(max_power_w: 60000.0, efficiency:
/// Constant(0.97))`.
pub type DcDcParams = DcDcConverter;

/// The DC/DC block; see the module docs.
#[derive(Clone, Debug)]
pub struct DcDc {
    conv: DcDcConverter,
    /// Bus-side `[discharge, charge]` limits \[W\] for the pack's last limits.
    limits_w: [f64; 2],
    /// `[request, bus, pack]` powers held \[W\] and their energies.
    flows: HeldFlows<3>,
    /// Emitted `[pack_w, max_discharge_w, max_charge_w]`.
    emitted: Emitted<3>,
}

block_ports!(DcDc {
    inputs: [
        /// Input `request_w`: bus-side power requested \[W\] (positive: to the bus).
        REQUEST_W: "request_w", POWER_W, Need::Required;
        /// Input `pack_max_discharge_w`: the pack's discharge limit \[W\].
        PACK_MAX_DISCHARGE_W: "pack_max_discharge_w", POWER_W;
        /// Input `pack_max_charge_w`: the pack's charge limit \[W\] (a magnitude).
        PACK_MAX_CHARGE_W: "pack_max_charge_w", POWER_W;
    ]
    outputs: [
        /// Output `pack_w`: pack-side power \[W\] (positive: the pack discharges).
        PACK_W: "pack_w", POWER_W, Arity::One;
        /// Output `max_discharge_w`: bus-side discharge limit \[W\].
        MAX_DISCHARGE_W: "max_discharge_w", POWER_W;
        /// Output `max_charge_w`: bus-side charge limit \[W\] (a magnitude).
        MAX_CHARGE_W: "max_charge_w", POWER_W;
    ]
});

impl DcDc {
    /// A validated converter at rest.
    pub fn new(conv: DcDcConverter) -> Result<DcDc, MachineError> {
        conv.validate()?;
        Ok(DcDc {
            limits_w: [conv.max_power_w; 2],
            conv,
            flows: HeldFlows::default(),
            emitted: Emitted::default(),
        })
    }

    /// Held `[request, bus, pack]` powers \[W\].
    pub fn powers_w(&self) -> [f64; 3] {
        self.flows.power_w()
    }

    fn now(&self) -> [f64; 3] {
        [self.flows.power_w()[2], self.limits_w[0], self.limits_w[1]]
    }
}

impl Atomic for DcDc {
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
        self.emitted.ta(self.now())
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted.record(self.now());
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.flows.elapse(e);
        let value = |p| bag.last_on(p).and_then(Msg::value).filter(|v| !v.is_nan());
        if let Some(v) = value(Self::PACK_MAX_DISCHARGE_W) {
            self.limits_w[0] = self.conv.bus_discharge_limit_w(v.max(0.0));
        }
        if let Some(v) = value(Self::PACK_MAX_CHARGE_W) {
            self.limits_w[1] = self.conv.bus_charge_limit_w(v.max(0.0));
        }
        if let Some(req) = value(Self::REQUEST_W).filter(|v| v.is_finite()) {
            let max = self.conv.max_power_w;
            let bus = req.clamp(-max, max);
            self.flows
                .set([req, bus, self.conv.pack_power_for_bus(bus)]);
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        self.emitted.send_changed(
            self.now(),
            [Self::PACK_W, Self::MAX_DISCHARGE_W, Self::MAX_CHARGE_W],
            out,
        );
    }
}

impl Block for DcDc {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let [request, bus, pack] = self.flows.energy_at(t);
        ledger.dcdc_loss += pack - bus;
        ledger.unserved += request - bus;
    }
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        let [_, bus, pack] = self.flows.power_w();
        out.column("bus_w", bus);
        out.column("pack_w", pack);
    }
    /// `pack_w` must reach a pack, and the pack limits come from that same pack.
    fn check_wiring(&self, w: &Wiring<'_>) -> Result<(), String> {
        w.require_receiver("pack_w", "the pack-side power")?;
        let packs: Vec<String> = w.my_receivers("pack_w").into_iter().map(|r| r.0).collect();
        for input in ["pack_max_discharge_w", "pack_max_charge_w"] {
            for (c, p) in w.my_sources(input) {
                if !packs.contains(&c) {
                    return Err(format!(
                        "{input} comes from {c}.{p}, but pack_w goes to {}: the limits must be \
                         those of the pack it feeds",
                        packs.join(", ")
                    ));
                }
            }
        }
        Ok(())
    }
}

impl BlockType for DcDc {
    const NAME: &'static str = "DcDc";
    type Params = DcDcParams;
    fn validate(params: &DcDcParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Offers that the topology has a DC network.
    fn describe(_params: &DcDcParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.dc_network, || Self::NAME);
    }
    fn build(params: &DcDcParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        DcDc::new(params.clone()).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::rig::{on, rel, Rig, LEDGER_TOL};
    use super::*;
    use crate::powertrain::physics::map::EfficiencyMap;

    fn dcdc() -> DcDc {
        DcDc::new(DcDcConverter {
            max_power_w: 10_000.0,
            efficiency: EfficiencyMap::constant(0.95).unwrap(),
        })
        .unwrap()
    }

    #[test]
    fn converts_books_its_loss_and_clamps_to_the_rating_as_unserved() {
        let mut r = Rig::new(dcdc());
        r.value(0.0, "request_w", 9_500.0)
            .value(2.0, "request_w", -5_000.0)
            .value(4.0, "request_w", 12_000.0)
            .run_until(5.0);
        let outs = r.outputs();
        let pack = on(&outs, "pack_w");
        assert!(rel(pack[0].1, 10_000.0) < 1e-12);
        assert!(rel(pack[1].1, -4_750.0) < 1e-12);
        assert!(rel(pack[2].1, 10_000.0 / 0.95) < 1e-12);
        let l = r.ledger::<DcDc>(5.0);
        let loss = 500.0 * 2.0 + 250.0 * 2.0 + (10_000.0 / 0.95 - 10_000.0);
        assert!(rel(l.dcdc_loss, loss) < LEDGER_TOL, "{}", l.dcdc_loss);
        assert!(rel(l.unserved, 2_000.0) < LEDGER_TOL);
    }

    #[test]
    fn passes_the_pack_limits_back_converted() {
        let mut r = Rig::new(dcdc());
        r.run_until(0.0);
        let outs = r.outputs();
        assert_eq!(on(&outs, "max_discharge_w"), [(0.0, 10_000.0)]);
        r.value(1.0, "pack_max_discharge_w", 5_000.0)
            .value(1.0, "pack_max_charge_w", 0.0)
            .run_until(2.0);
        let outs = r.outputs();
        assert!(rel(on(&outs, "max_discharge_w")[0].1, 4_750.0) < 1e-12);
        assert_eq!(on(&outs, "max_charge_w"), [(1.0, 0.0)]);
    }
}
