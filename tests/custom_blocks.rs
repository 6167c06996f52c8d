//! A user's own block through the same registry as the built-in ones: registered, named in
//! RON, validated with the component's name, built, run with the ledger closed; and the errors
//! around it (unregistered, registered twice, bad parameters, an unconnected required input).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use evdevs::block_ports;
use evdevs::cycle::DriveCycle;
use evdevs::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
use evdevs::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe};
use evdevs::powertrain::signal::POWER_W;
use evdevs::powertrain::{Battery, Ledger, Msg, ParamError};
use evdevs::run::{run, RunError, RunOptions};
use evdevs::topology::{self, ComponentSpec, LoadOptions, Registry, RegistryError, TopologyError};

/// The ledger must close to this relative error.
const BALANCE_TOL: f64 = 1e-6;

fn bolt_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bev_bolt.ron")
}

/// A solar roof feeding a constant power into the battery (`source_w`) from t = 0.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SolarParams {
    /// Power [W], ≥ 0.
    power_w: f64,
}

struct Solar {
    power_w: f64,
    emitted: bool,
}

block_ports!(Solar {
    inputs: [
        /// A required input, to check that the loader enforces the need.
        SWITCH: "switch", POWER_W, Need::Required;
    ]
    outputs: [
        /// Power fed to the battery [W].
        POWER: "power_w", POWER_W;
    ]
});

impl Atomic for Solar {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        if self.emitted {
            Duration::INFINITY
        } else {
            Duration::ZERO
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted = true;
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, _bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        out.send(Self::POWER, Msg::Value(self.power_w));
    }
}

impl Block for Solar {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        ledger.other_source += self.power_w * t.as_secs();
    }
    fn probe(&self, t: Time, out: &mut Probe<'_>) {
        out.column("energy_j", self.power_w * t.as_secs());
    }
}

impl BlockType for Solar {
    const NAME: &'static str = "SolarRoof";
    type Params = SolarParams;
    fn validate(p: &SolarParams) -> Result<(), BlockError> {
        if p.power_w.is_finite() && p.power_w >= 0.0 {
            Ok(())
        } else {
            Err(BlockError::invalid(ParamError::Invalid {
                field: "power_w",
                value: p.power_w,
                requirement: "must be finite and ≥ 0".into(),
            }))
        }
    }
    fn build(p: &SolarParams, _ctx: &BuildContext<'_>) -> Result<Solar, BlockError> {
        Self::validate(p)?;
        Ok(Solar {
            power_w: p.power_w,
            emitted: false,
        })
    }
}

fn registry() -> Registry {
    let mut r = Registry::builtin();
    r.register::<Solar>().expect("a new name");
    r
}

/// The Bolt with a solar roof of `power` (RON text), wired to the battery's `source_w`, and
/// its switch coupled when `switch`.
fn bolt_with_solar(power: &str, switch: bool) -> String {
    let bolt = std::fs::read_to_string(bolt_path()).unwrap();
    let extra = if switch {
        r#"("solar.power_w", "battery.source_w"), ("driver.demand_w", "solar.switch"),"#
    } else {
        r#"("solar.power_w", "battery.source_w"),"#
    };
    let text = bolt
        .replacen(
            "components: [",
            &format!("components: [\n        (\"solar\", SolarRoof((power_w: {power}))),"),
            1,
        )
        .replacen("couplings: [", &format!("couplings: [\n        {extra}"), 1);
    assert_ne!(text, bolt);
    text
}

fn opts(registry: Registry) -> LoadOptions {
    LoadOptions {
        cycle: Some(DriveCycle::bundled("udds").unwrap()),
        registry,
        ..LoadOptions::default()
    }
}

fn load(text: &str, registry: Registry) -> Result<topology::Model, TopologyError> {
    let file = topology::parse_str_with(text, &bolt_path(), &registry)?;
    topology::build(file, &bolt_path(), &opts(registry))
}

#[test]
fn a_registered_block_is_named_in_ron_and_runs_with_the_ledger_closed() {
    let mut model = load(&bolt_with_solar("500.0", true), registry()).expect("loads");
    let solar = model
        .blocks
        .iter()
        .find(|b| b.kind.is::<Solar>())
        .expect("the solar roof is a block of the model");
    assert_eq!(solar.path, "bev_bolt.solar");
    assert_eq!(solar.kind.name(), "SolarRoof");
    let r = run(&mut model, &RunOptions::default()).expect("runs");
    let s = &r.summary;
    assert!(
        s.energy_balance_rel_error <= BALANCE_TOL,
        "{}",
        s.energy_balance_rel_error
    );
    // 500 W for the whole cycle entered through the roof.
    let expected = 500.0 * s.duration_s;
    assert!((r.ledger.other_source - expected).abs() <= 1e-9 * expected);
    assert!(r.series.column("solar.energy_j").is_some());
    // The battery ends fuller than without the roof.
    let mut plain = topology::load(&bolt_path(), &opts(Registry::builtin())).unwrap();
    let p = run(&mut plain, &RunOptions::default()).unwrap();
    assert!(s.soc_final.unwrap() > p.summary.soc_final.unwrap());
}

#[test]
fn an_unregistered_block_type_is_a_syntax_error_with_the_known_names() {
    let e = load(&bolt_with_solar("500.0", true), Registry::builtin())
        .err()
        .expect("SolarRoof is not built in");
    let msg = e.to_string();
    assert!(
        matches!(e, TopologyError::Syntax { .. }) && msg.contains("bev_bolt.ron:"),
        "{msg}"
    );
    assert!(
        msg.contains("`SolarRoof`") && msg.contains("`Battery`"),
        "{msg}"
    );
    // With the type registered, a typo suggests it.
    let e = load(
        &bolt_with_solar("500.0", true).replace("SolarRoof((", "SolarRof(("),
        registry(),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("did you mean `SolarRoof`"), "{e}");
}

#[test]
fn a_block_type_is_registered_once() {
    let mut r = registry();
    assert_eq!(
        r.register::<Solar>().unwrap_err(),
        RegistryError::Duplicate("SolarRoof")
    );
    assert_eq!(
        r.register::<Battery>().unwrap_err(),
        RegistryError::Duplicate("Battery")
    );
    assert!(r.contains("SolarRoof") && !Registry::builtin().contains("SolarRoof"));
}

#[test]
fn bad_parameters_and_unconnected_inputs_name_the_component() {
    let e = load(&bolt_with_solar("-5.0", true), registry())
        .err()
        .unwrap();
    assert!(
        matches!(&e, TopologyError::Invalid { component, message, .. }
            if component == "bev_bolt.solar" && message.contains("power_w")),
        "{e}"
    );
    let e = load(&bolt_with_solar("\"bright\"", true), registry())
        .err()
        .unwrap();
    assert!(matches!(e, TopologyError::Syntax { .. }), "{e}");
    let e = load(&bolt_with_solar("500.0", false), registry())
        .err()
        .unwrap();
    assert!(
        matches!(&e, TopologyError::Unconnected { component, port, .. }
            if component == "bev_bolt.solar" && port == "switch"),
        "{e}"
    );
}

#[test]
fn parameters_are_read_and_changed_through_the_block_type() {
    let text = bolt_with_solar("500.0", true);
    let mut file = topology::parse_str_with(&text, &bolt_path(), &registry()).unwrap();
    let solar = file.component_mut("solar").unwrap();
    assert_eq!(solar.type_name(), "SolarRoof");
    assert!(solar.params::<Battery>().is_none());
    solar.params_mut::<Solar>().unwrap().power_w = 0.0;
    let ComponentSpec::Block(b) = file.component("solar").unwrap() else {
        panic!("a block");
    };
    let ron_text = b.to_ron().unwrap();
    assert!(ron_text.starts_with("SolarRoof(("), "{ron_text}");
    let back = topology::parse_str_with(
        &format!("(name: \"t\", components: [(\"s\", {ron_text})])"),
        Path::new("t.ron"),
        &registry(),
    )
    .unwrap();
    assert_eq!(back.components[0].1.params::<Solar>().unwrap().power_w, 0.0);
}

/// A block that books a loss no energy flowed into: 2 kW of `other_loss` from t = 0 with
/// nothing coupled to it (a converter that books its loss twice, say).
struct Leaky;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LeakyParams {}

block_ports!(Leaky {
    inputs: []
    outputs: []
});

/// The loss Leaky books [W].
const LEAK_W: f64 = 2000.0;

impl Atomic for Leaky {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        Duration::INFINITY
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, _bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        Ok(())
    }
    fn lambda(&self, _out: &mut Outbox<'_, Msg>) {}
}

impl Block for Leaky {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        ledger.other_loss += LEAK_W * t.as_secs();
    }
}

impl BlockType for Leaky {
    const NAME: &'static str = "Leaky";
    type Params = LeakyParams;
    fn build(_p: &LeakyParams, _ctx: &BuildContext<'_>) -> Result<Leaky, BlockError> {
        Ok(Leaky)
    }
}

fn leaky_bolt() -> topology::Model {
    let mut r = Registry::builtin();
    r.register::<Leaky>().expect("a new name");
    let bolt = std::fs::read_to_string(bolt_path()).unwrap();
    let text = bolt.replacen(
        "components: [",
        "components: [\n        (\"dcdc\", Leaky(())),",
        1,
    );
    load(&text, r).expect("loads")
}

#[test]
fn a_block_booking_energy_that_never_flowed_fails_the_run_naming_it() {
    let mut model = leaky_bolt();
    let e = run(&mut model, &RunOptions::default())
        .err()
        .expect("the ledger does not close");
    let RunError::Unbalanced { rel_error, report } = &e else {
        panic!("not an imbalance: {e}");
    };
    assert!(*rel_error > BALANCE_TOL && *rel_error == report.rel_error);
    // 2 kW over the whole UDDS went missing, and the leaky block's own net says so.
    let leak = LEAK_W * DriveCycle::bundled("udds").unwrap().duration_s();
    assert!(
        (report.gap_j() + leak).abs() < 1e-3 * leak,
        "{}",
        report.gap_j()
    );
    let dcdc = report
        .components
        .iter()
        .find(|c| c.component == "bev_bolt.dcdc")
        .expect("the leaky block is listed");
    assert_eq!(dcdc.kind, "Leaky");
    assert_eq!(dcdc.net_j(), -dcdc.ledger.other_loss);
    assert!((dcdc.ledger.other_loss - leak).abs() < 1e-9 * leak);
    // Listed among the largest, with its term; the silent blocks are named too.
    let msg = e.to_string();
    assert!(msg.contains("bev_bolt.dcdc [Leaky]"), "{msg}");
    assert!(msg.contains("other_loss"), "{msg}");
    assert!(msg.contains("booked nothing: bev_bolt.driver"), "{msg}");
    assert!(msg.contains("allow_unbalanced"), "{msg}");
    // The bookings by component sum to the run's ledger.
    let sum: f64 = report.components.iter().map(|c| c.net_j()).sum();
    assert!((sum - report.gap_j()).abs() < 1e-6 * report.sources_j);
}

#[test]
fn allow_unbalanced_returns_the_result_with_its_imbalance() {
    let mut model = leaky_bolt();
    let allow = RunOptions {
        allow_unbalanced: true,
        ..RunOptions::default()
    };
    let r = run(&mut model, &allow).expect("runs when allowed");
    assert!(r.summary.energy_balance_rel_error > BALANCE_TOL);
    let i = r.imbalance().expect("still reported");
    assert_eq!(i.rel_error, r.summary.energy_balance_rel_error);
    assert_eq!(r.components.len(), model.blocks.len());
    // A good run has none.
    let mut plain = topology::load(&bolt_path(), &opts(Registry::builtin())).unwrap();
    let p = run(&mut plain, &RunOptions::default()).unwrap();
    assert!(p.imbalance().is_none());
}
