//! This example demonstrates a block that is not built in — a DC/DC converter between the
//! battery and the traction inverter's bus — defined here, registered with the topology
//! loader, named in RON like any built-in block, and run over UDDS.
//!
//! ```text
//!   motor ──elec_w──► inverter ──dc_w──► chopper ──battery_w──► battery
//!                                 [W]   bus_w            [W]  load_w
//! ```
//!
//! The converter draws `P_battery = P_bus/η` from the battery while the bus draws power and
//! returns `P_battery = P_bus·η` while the motor regenerates; the difference is booked as the
//! ledger's `other_loss`, so the energy balance still closes. The model is the bundled
//! `models/bev_bolt.ron` with the converter inserted: its RON text gets one more component,
//! `("chopper", Chopper((efficiency: 0.98)))`, and the `inverter.dc_w → battery.load_w` coupling goes
//! through it.
//!
//! Run: `cargo run --release --example custom_block`

use std::path::Path;
use std::process::ExitCode;

use serde::{Deserialize, Serialize};

use evdevs::block_ports;
use evdevs::cycle::DriveCycle;
use evdevs::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
use evdevs::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe};
use evdevs::powertrain::blocks::held::HeldFlows;
use evdevs::powertrain::signal::POWER_W;
use evdevs::powertrain::{Ledger, Msg, ParamError};
use evdevs::run::{self, RunOptions};
use evdevs::topology::{self, LoadOptions, Registry};

/// The converter's parameters. RON: `(efficiency: 0.98)`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ChopperParams {
    /// One-way efficiency [-] in (0, 1], both directions.
    efficiency: f64,
}

/// The DC/DC converter block: zero-delay, like the built-in Inverter.
struct Chopper {
    efficiency: f64,
    /// Held `[bus, battery]` powers [W] and the energies [J] they carried.
    flows: HeldFlows<2>,
    /// Battery-side power last emitted [W] (receivers start from 0).
    emitted_w: f64,
}

block_ports!(Chopper {
    inputs: [
        /// Power the bus draws from the converter [W] (negative: regenerating).
        BUS_W: "bus_w", POWER_W, Need::Required;
    ]
    outputs: [
        /// Power the converter draws from the battery [W].
        BATTERY_W: "battery_w", POWER_W;
    ]
});

impl Chopper {
    fn battery_w(&self, bus_w: f64) -> f64 {
        if bus_w >= 0.0 {
            bus_w / self.efficiency
        } else {
            bus_w * self.efficiency
        }
    }
}

impl Atomic for Chopper {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        if self.flows.power_w()[1] != self.emitted_w {
            Duration::ZERO
        } else {
            Duration::INFINITY
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted_w = self.flows.power_w()[1];
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.flows.elapse(e);
        if let Some(bus) = bag.on(Self::BUS_W).filter_map(Msg::value).last() {
            self.flows.set([bus, self.battery_w(bus)]);
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        out.send(Self::BATTERY_W, Msg::Value(self.flows.power_w()[1]));
    }
}

impl Block for Chopper {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let [bus_j, battery_j] = self.flows.energy_at(t);
        ledger.other_loss += battery_j - bus_j;
    }
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        let [bus, battery] = self.flows.power_w();
        out.column("bus_w", bus);
        out.column("battery_w", battery);
    }
}

impl BlockType for Chopper {
    const NAME: &'static str = "Chopper";
    type Params = ChopperParams;
    fn validate(p: &ChopperParams) -> Result<(), BlockError> {
        if p.efficiency > 0.0 && p.efficiency <= 1.0 {
            Ok(())
        } else {
            Err(BlockError::invalid(ParamError::Invalid {
                field: "efficiency",
                value: p.efficiency,
                requirement: "must be in (0, 1]".into(),
            }))
        }
    }
    fn build(p: &ChopperParams, _ctx: &BuildContext<'_>) -> Result<Chopper, BlockError> {
        Self::validate(p)?;
        Ok(Chopper {
            efficiency: p.efficiency,
            flows: HeldFlows::default(),
            emitted_w: 0.0,
        })
    }
}

/// The bundled Bolt with the converter between inverter and battery.
fn bolt_with_dcdc(bolt: &str) -> Option<String> {
    const COMPONENTS: &str = "components: [";
    const COUPLING: &str = r#"("inverter.dc_w", "battery.load_w"),"#;
    if !bolt.contains(COMPONENTS) || !bolt.contains(COUPLING) {
        return None;
    }
    Some(
        bolt.replacen(
            COMPONENTS,
            "components: [\n        (\"chopper\", Chopper((efficiency: 0.98))),",
            1,
        )
        .replacen(
            COUPLING,
            r#"("inverter.dc_w", "chopper.bus_w"), ("chopper.battery_w", "battery.load_w"),"#,
            1,
        ),
    )
}

fn main() -> ExitCode {
    match run_example() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run_example() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/models/bev_bolt.ron"));
    let bolt = std::fs::read_to_string(path)?;
    let text =
        bolt_with_dcdc(&bolt).ok_or("models/bev_bolt.ron changed: no anchor for the DC/DC")?;

    let mut registry = Registry::builtin();
    registry.register::<Chopper>()?;
    let opts = LoadOptions {
        cycle: Some(DriveCycle::bundled("udds")?),
        registry: registry.clone(),
        ..LoadOptions::default()
    };
    let with = {
        let file = topology::parse_str_with(&text, path, &registry)?;
        let mut model = topology::build(file, path, &opts)?;
        run::run(&mut model, &RunOptions::default())?
    };
    let without = run::run(&mut topology::load(path, &opts)?, &RunOptions::default())?;

    print!("{}", with.summary.human_table());
    let (w, wo) = (&with.summary, &without.summary);
    println!(
        "DC/DC loss {:.4} kWh; {:.2} Wh/km with the converter, {:.2} Wh/km without",
        with.ledger.other_loss / 3.6e6,
        w.battery_wh_per_km,
        wo.battery_wh_per_km
    );
    println!("energy balance error {:.3e}", w.energy_balance_rel_error);
    if w.energy_balance_rel_error.is_nan() || w.energy_balance_rel_error > 1e-6 {
        return Err("the energy balance does not close".into());
    }
    if w.battery_wh_per_km <= wo.battery_wh_per_km || with.ledger.other_loss <= 0.0 {
        return Err("the converter should cost energy".into());
    }
    Ok(())
}
