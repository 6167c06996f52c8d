//! The DC bus: a zero-delay junction joining any number of loads and sources with one or more
//! storage terminals (battery packs, directly or through a [`DcDc`](super::dcdc::DcDc)
//! converter), power balanced at every instant.
//!
//! RON: `("bus", DcBus((packs: ["main", "boost"], sharing: Capacity)))`. Each name in
//! `packs` is a Battery component of the same topology file (its capacity weights the SOC
//! and the [`Sharing::Capacity`] rule) and gives the bus a terminal of four ports:
//!
//! * ← `{pack}_w` (power_w, one receiver): the power the terminal must deliver to the bus
//!   (negative: take) — couple it to the pack's `load_w`, or to a DC/DC's `request_w`;
//! * → `{pack}_soc`, `{pack}_max_discharge_w`, `{pack}_max_charge_w` (required): the
//!   pack's SOC and what the terminal can deliver and take now (from the pack, or from the
//!   DC/DC in front of it, which converts the pack's limits to the bus side).
//!
//! and the bus's own ports:
//!
//! * → `load_w` (power_w, **sums** its sources: any number of couplings): power drawn from
//!   the bus (inverters' `dc_w`, aux loads; negative when a motor regenerates);
//! * → `source_w` (power_w, sums its sources): power fed into the bus (generators' `elec_w`);
//! * `aux_w` (parameter): a constant aux load on the bus \[W\];
//! * ← `soc` (energy-weighted SOC `Σ SOCᵢ·Eᵢ / Σ Eᵢ`), `max_discharge_w`, `max_charge_w`
//!   (the terminals' limits summed, net of the bus's `aux_w`: what the loads may still draw
//!   and give): what a Controller reads from a single battery.
//!
//! **Balance.** The net demand `D = Σ load + aux − Σ source` is shared by the [`Sharing`] rule
//! ([`share`]): each terminal within its limit while the total allows, the shares summing to
//! `D`. The bus stores and loses nothing; it books `bus_residual = ∫(Σ load − Σ source −
//! Σ shares) dt`, 0 to rounding, so that a wrong bus would show in the ledger.
//!
//! **Timing.** Zero delay: on an input the bus re-shares and, if any output changed, emits the
//! changed ones at the same instant (σ = 0).

use serde::{Deserialize, Serialize};

use crate::devs::{
    Arity, Atomic, Bag, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Time,
};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Wiring};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::sharing::{share, Sharing, Terminal};
use crate::powertrain::signal::{Msg, POWER_W, SOC};
use crate::powertrain::vehicle::Vehicle;

use super::held::HeldFlows;

/// DC bus parameters. RON: `(packs: ["main", "boost"], sharing: Priority)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcBusParams {
    /// The storage terminals, each named after a Battery component of the same topology
    /// file, in priority order for [`Sharing::Priority`]; at least one.
    pub packs: Vec<String>,
    /// How the net demand is shared between them (default [`Sharing::Capacity`]).
    #[serde(default)]
    pub sharing: Sharing,
    /// A constant auxiliary load on the bus \[W\], ≥ 0 (default 0): put the vehicle's aux
    /// here rather than on one pack, whose limit would then not leave room for it.
    #[serde(default)]
    pub aux_w: f64,
}

/// An invalid DC bus.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DcBusError {
    /// A negative or non-finite aux load.
    #[error("aux_w = {0}: must be finite and ≥ 0")]
    Aux(f64),
    /// No storage terminal.
    #[error("packs: at least one pack is needed (a bus with no storage cannot balance)")]
    NoPacks,
    /// More than [`MAX_PACKS`] terminals.
    #[error("packs: {0} packs; a bus takes at most 8")]
    TooMany(usize),
    /// A pack name that cannot make port names.
    #[error("packs: \"{0}\" must be a non-empty component name without '.'")]
    BadName(String),
    /// A pack listed twice.
    #[error("packs: \"{0}\" is listed twice")]
    Duplicate(String),
    /// A pack name that is no Battery of the topology.
    #[error("packs: \"{name}\" is not a Battery component of this topology (Batteries: {known})")]
    UnknownPack {
        /// The name.
        name: String,
        /// The Battery components that exist.
        known: String,
    },
}

/// Input indices of the bus's own ports; terminal `i` has inputs `2 + 3i ..= 4 + 3i`.
const LOAD_W: InPort = InPort(0);
const SOURCE_W: InPort = InPort(1);
/// Outputs: combined `soc`, `max_discharge_w`, `max_charge_w`, then `{pack}_w` per terminal.
const COMBINED: usize = 3;

/// The DC bus block; see the module docs.
#[derive(Clone, Debug)]
pub struct DcBus {
    names: Vec<String>,
    sharing: Sharing,
    inputs: Vec<PortDecl>,
    needs: Vec<Need>,
    outputs: Vec<PortDecl>,
    /// Held value of each lane of `load_w` / `source_w` \[W\].
    loads: Vec<f64>,
    sources: Vec<f64>,
    terminals: Vec<Terminal>,
    soc: Vec<f64>,
    aux_w: f64,
    /// Current shares \[W\] (positive: the terminal delivers).
    shares: Vec<f64>,
    /// Current and last emitted output values.
    now: Vec<f64>,
    emitted: Vec<f64>,
    /// `[Σ load, Σ source, Σ shares, aux]` held, and their energies.
    flows: HeldFlows<4>,
}

impl DcBus {
    /// A bus over terminals with the given capacities \[J\] (checked names).
    pub fn new(params: &DcBusParams, capacities_j: &[f64]) -> Result<DcBus, DcBusError> {
        check(params)?;
        let n = params.packs.len();
        let mut inputs = vec![
            PortDecl::with_arity("load_w", POWER_W, Arity::Sum),
            PortDecl::with_arity("source_w", POWER_W, Arity::Sum),
        ];
        let mut needs = vec![Need::Optional, Need::Optional];
        let mut outputs = vec![
            PortDecl::new("soc", SOC),
            PortDecl::new("max_discharge_w", POWER_W),
            PortDecl::new("max_charge_w", POWER_W),
        ];
        for p in &params.packs {
            for (suffix, kind) in [
                ("soc", SOC),
                ("max_discharge_w", POWER_W),
                ("max_charge_w", POWER_W),
            ] {
                inputs.push(PortDecl::owned(format!("{p}_{suffix}"), kind).arity(Arity::One));
                needs.push(Need::Required);
            }
            outputs.push(PortDecl::owned(format!("{p}_w"), POWER_W).arity(Arity::One));
        }
        let terminals = capacities_j
            .iter()
            .map(|&c| Terminal {
                capacity_j: c,
                max_discharge_w: 0.0,
                max_charge_w: 0.0,
            })
            .collect();
        Ok(DcBus {
            names: params.packs.clone(),
            sharing: params.sharing,
            inputs,
            needs,
            outputs,
            loads: Vec::new(),
            sources: Vec::new(),
            terminals,
            soc: vec![0.0; n],
            aux_w: params.aux_w,
            shares: vec![0.0; n],
            now: vec![0.0; COMBINED + n],
            emitted: vec![0.0; COMBINED + n],
            flows: {
                let mut f = HeldFlows::default();
                f.set([0.0, 0.0, 0.0, params.aux_w]);
                f
            },
        })
    }

    /// The terminals' pack names, in order.
    pub fn packs(&self) -> &[String] {
        &self.names
    }

    /// Net demand on the terminals `Σ load + aux − Σ source` \[W\].
    pub fn demand_w(&self) -> f64 {
        self.loads.iter().sum::<f64>() + self.aux_w - self.sources.iter().sum::<f64>()
    }

    /// Current share of terminal `i` \[W\].
    pub fn share_w(&self, i: usize) -> f64 {
        self.shares[i]
    }

    /// The energy-weighted SOC of the terminals [-] (the plain mean if the capacities give no
    /// finite weights).
    pub fn soc(&self) -> f64 {
        let total: f64 = self.terminals.iter().map(|t| t.capacity_j).sum();
        if total > 0.0 && total.is_finite() {
            self.terminals
                .iter()
                .zip(&self.soc)
                .map(|(t, s)| (t.capacity_j / total) * s)
                .sum::<f64>()
        } else {
            self.soc.iter().sum::<f64>() / self.soc.len().max(1) as f64
        }
    }

    fn update(&mut self) {
        let load: f64 = self.loads.iter().sum();
        let source: f64 = self.sources.iter().sum();
        share(
            self.sharing,
            load + self.aux_w - source,
            &self.terminals,
            &mut self.shares,
        );
        let soc = self.soc();
        self.now[0] = soc;
        // What the loads may still draw (take): the terminals' limits net of the bus's aux.
        let dis: f64 = self.terminals.iter().map(|t| t.max_discharge_w).sum();
        let chg: f64 = self.terminals.iter().map(|t| t.max_charge_w).sum();
        self.now[1] = (dis - self.aux_w).max(0.0);
        self.now[2] = chg + self.aux_w;
        self.now[COMBINED..].copy_from_slice(&self.shares);
        self.flows
            .set([load, source, self.shares.iter().sum::<f64>(), self.aux_w]);
    }
}

fn check(params: &DcBusParams) -> Result<(), DcBusError> {
    if !(params.aux_w.is_finite() && params.aux_w >= 0.0) {
        return Err(DcBusError::Aux(params.aux_w));
    }
    if params.packs.is_empty() {
        return Err(DcBusError::NoPacks);
    }
    if params.packs.len() > MAX_PACKS {
        return Err(DcBusError::TooMany(params.packs.len()));
    }
    for (i, p) in params.packs.iter().enumerate() {
        if p.is_empty() || p.contains('.') {
            return Err(DcBusError::BadName(p.clone()));
        }
        if params.packs[..i].contains(p) {
            return Err(DcBusError::Duplicate(p.clone()));
        }
    }
    Ok(())
}

/// Checks terminal `pack` (see [`DcBus::check_wiring`](Block::check_wiring)).
fn terminal(w: &Wiring<'_>, pack: &str) -> Result<(), String> {
    let load = (pack.to_string(), "load_w".to_string());
    let out = format!("{pack}_w");
    let to = w.my_receivers(&out);
    // The block between the bus and the pack, if any.
    let between: Option<String> = match to.as_slice() {
        [r] if *r == load => None,
        [(c, _)] if (w.downstream)(c).contains(&load) => Some(c.clone()),
        _ => {
            let got: Vec<String> = to.iter().map(|(c, p)| format!("{c}.{p}")).collect();
            return Err(format!(
                "{out} must reach {pack}.load_w (directly or through a DcDc), but goes to {}",
                if got.is_empty() {
                    "nothing".into()
                } else {
                    got.join(", ")
                }
            ));
        }
    };
    let allowed = |c: &str| c == w.component || Some(c) == between.as_deref();
    for (input, from_pack_only) in [
        (format!("{pack}_soc"), true),
        (format!("{pack}_max_discharge_w"), false),
        (format!("{pack}_max_charge_w"), false),
    ] {
        for (c, p) in w.my_sources(&input) {
            if c != pack && (from_pack_only || Some(c.as_str()) != between.as_deref()) {
                return Err(format!(
                    "{input} comes from {c}.{p}: it must come from the pack {pack}{}",
                    if from_pack_only {
                        ""
                    } else {
                        " (or the DcDc in front of it)"
                    }
                ));
            }
        }
    }
    for port in ["max_discharge_w", "max_charge_w"] {
        for (c, p) in (w.receivers)(pack, port) {
            if !allowed(&c) {
                return Err(format!(
                    "{pack}.{port} also goes to {c}.{p}: {pack} is a terminal of this bus; read \
                     the bus's combined limits instead ({}.{port})",
                    w.component
                ));
            }
        }
    }
    Ok(())
}

/// Indices where `now` differs from `emitted`, bit for bit (a NaN equals itself here, so it
/// cannot keep the bus firing).
fn changed<'a>(now: &'a [f64], emitted: &'a [f64]) -> impl Iterator<Item = usize> + 'a {
    now.iter()
        .zip(emitted)
        .enumerate()
        .filter(|(_, (a, b))| a.to_bits() != b.to_bits())
        .map(|(i, _)| i)
}

/// Sets `lanes[lane]` to `v`, growing the list the first time a lane appears.
fn hold(lanes: &mut Vec<f64>, lane: u32, v: f64) {
    let i = lane as usize;
    if i >= lanes.len() {
        lanes.resize(i + 1, 0.0);
    }
    lanes[i] = v;
}

impl Atomic for DcBus {
    type Msg = Msg;
    /// A zero-delay responder: answered within the step of its input.
    fn combinational(&self) -> bool {
        true
    }
    fn input_ports(&self) -> &[PortDecl] {
        &self.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        &self.outputs
    }
    fn ta(&self) -> Duration {
        if changed(&self.now, &self.emitted).next().is_some() {
            Duration::ZERO
        } else {
            Duration::INFINITY
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted.copy_from_slice(&self.now);
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.flows.elapse(e);
        for (port, lane, m) in bag.iter_lanes() {
            let Some(v) = m.value().filter(|v| !v.is_nan()) else {
                continue;
            };
            match port {
                LOAD_W => hold(&mut self.loads, lane, v),
                SOURCE_W => hold(&mut self.sources, lane, v),
                InPort(k) => {
                    let k = k as usize - 2;
                    let (i, which) = (k / 3, k % 3);
                    match which {
                        0 => self.soc[i] = v,
                        1 => self.terminals[i].max_discharge_w = v.max(0.0),
                        _ => self.terminals[i].max_charge_w = v.max(0.0),
                    }
                }
            }
        }
        self.update();
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        for i in changed(&self.now, &self.emitted) {
            out.send(OutPort(i as u32), Msg::Value(self.now[i]));
        }
    }
}

impl Block for DcBus {
    fn input_needs(&self) -> &[Need] {
        &self.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let [load, source, storage, aux] = self.flows.energy_at(t);
        ledger.aux += aux;
        ledger.bus_residual += load + aux - source - storage;
    }
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        let [load, source, _, _] = self.flows.power_w();
        out.column("load_w", load);
        out.column("source_w", source);
        out.column("soc", self.soc());
        for (name, share) in TERMINAL_COLUMNS.iter().zip(&self.shares) {
            out.column(name, *share);
        }
    }
    /// Each terminal reaches its own pack: `{pack}_w` goes to the pack's `load_w`, directly
    /// or through one block (a DcDc); `{pack}_soc` comes from the pack; the limits from the
    /// pack or that block; and the pack's limits reach nothing but the bus or that block (a
    /// Controller reading one pack of a bus would plan with a part of it).
    fn check_wiring(&self, w: &Wiring<'_>) -> Result<(), String> {
        for pack in &self.names {
            terminal(w, pack)?;
        }
        Ok(())
    }
}

/// Series columns of the terminals' shares, in the order of `packs` (at most
/// [`MAX_PACKS`]).
const TERMINAL_COLUMNS: [&str; MAX_PACKS] = [
    "share0_w", "share1_w", "share2_w", "share3_w", "share4_w", "share5_w", "share6_w", "share7_w",
];

/// Most storage terminals on one bus.
pub const MAX_PACKS: usize = 8;

impl BlockType for DcBus {
    const NAME: &'static str = "DcBus";
    type Params = DcBusParams;
    fn validate(params: &DcBusParams) -> Result<(), BlockError> {
        check(params).map_err(BlockError::invalid)
    }
    /// Offers that the topology has a DC network.
    fn describe(_params: &DcBusParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.dc_network, || Self::NAME);
    }
    fn build(params: &DcBusParams, ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        let caps = params
            .packs
            .iter()
            .map(|p| {
                ctx.vehicle
                    .pack(p)
                    .map(|f| f.capacity_j)
                    .ok_or_else(|| DcBusError::UnknownPack {
                        name: p.clone(),
                        known: Vehicle::components(&ctx.vehicle.packs),
                    })
            })
            .collect::<Result<Vec<f64>, DcBusError>>()
            .map_err(BlockError::invalid)?;
        DcBus::new(params, &caps).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::rig::{on, rel, Rig, LEDGER_TOL};
    use super::*;

    fn bus(sharing: Sharing, caps: &[f64]) -> DcBus {
        let packs = (0..caps.len()).map(|i| format!("p{i}")).collect();
        let params = DcBusParams {
            packs,
            sharing,
            aux_w: 100.0,
        };
        DcBus::new(&params, caps).unwrap()
    }

    #[test]
    fn load_w_sums_its_lanes_and_the_shares_balance_them() {
        let mut r = Rig::with_sources(
            bus(Sharing::Capacity, &[3.0, 1.0]),
            &[("second", "load_w"), ("third", "load_w")],
        );
        for p in ["p0", "p1"] {
            r.value(0.0, &format!("{p}_max_discharge_w"), 1e6).value(
                0.0,
                &format!("{p}_max_charge_w"),
                1e6,
            );
        }
        r.value(0.0, "p0_soc", 0.5).value(0.0, "p1_soc", 0.9);
        r.value(1.0, "load_w", 1_000.0)
            .value(1.0, "second", 2_000.0)
            .value(2.0, "third", 900.0)
            .value(3.0, "second", 0.0)
            .value(4.0, "source_w", 4_000.0)
            .run_until(10.0);
        let outs = r.outputs();
        // Each lane is held: at 2 s the demand is 1000 + 2000 + 900 + aux 100 = 4000 W.
        let p0 = on(&outs, "p0_w");
        let p1 = on(&outs, "p1_w");
        let at = |v: &[(f64, f64)], t: f64| v.iter().rev().find(|(s, _)| *s <= t).unwrap().1;
        assert!(rel(at(&p0, 2.0) + at(&p1, 2.0), 4_000.0) < 1e-12);
        assert!(rel(at(&p0, 2.0), 3_000.0) < 1e-12, "{p0:?}");
        // A lane set back to 0 leaves the others: 1000 + 900 + 100 at 3 s.
        assert!(rel(at(&p0, 3.0) + at(&p1, 3.0), 2_000.0) < 1e-12);
        // A source beyond the loads charges the packs: 2000 − 4000 = −2000 W.
        assert!(rel(at(&p0, 4.0) + at(&p1, 4.0), -2_000.0) < 1e-12);
        // SOC weighted by capacity: (3·0.5 + 0.9)/4.
        let soc = on(&outs, "soc");
        assert!(rel(soc.last().unwrap().1, 0.6) < 1e-12);
        // The limits summed, net of the bus's 100 W aux.
        assert_eq!(on(&outs, "max_discharge_w").last().unwrap().1, 2e6 - 100.0);
        assert_eq!(on(&outs, "max_charge_w").last().unwrap().1, 2e6 + 100.0);
        // Lossless: the residual is 0, the aux booked.
        let l = r.ledger::<DcBus>(10.0);
        assert!(l.bus_residual.abs() < LEDGER_TOL, "{}", l.bus_residual);
        assert!(rel(l.aux, 1_000.0) < LEDGER_TOL);
    }

    #[test]
    fn outputs_only_what_changed_and_priority_fills_in_order() {
        let mut r = Rig::new(bus(Sharing::Priority, &[1.0, 1.0]));
        r.value(0.0, "p0_max_discharge_w", 500.0)
            .value(0.0, "p1_max_discharge_w", 1e5)
            .value(1.0, "load_w", 1_900.0)
            .value(2.0, "load_w", 1_900.0)
            .run_until(3.0);
        let outs = r.outputs();
        let p0 = on(&outs, "p0_w");
        let p1 = on(&outs, "p1_w");
        assert_eq!(p0.last().unwrap(), &(1.0, 500.0));
        assert_eq!(p1.last().unwrap(), &(1.0, 1_500.0));
        assert!(
            !p0.iter().any(|(t, _)| *t == 2.0),
            "an unchanged input emits nothing"
        );
    }

    #[test]
    fn bad_parameters_are_refused_naming_the_problem() {
        let p = |packs: &[&str], aux_w: f64| DcBusParams {
            packs: packs.iter().map(|s| s.to_string()).collect(),
            sharing: Sharing::Capacity,
            aux_w,
        };
        assert_eq!(check(&p(&[], 0.0)), Err(DcBusError::NoPacks));
        assert!(matches!(
            check(&p(&["a", "a"], 0.0)),
            Err(DcBusError::Duplicate(_))
        ));
        assert!(matches!(
            check(&p(&["a.b"], 0.0)),
            Err(DcBusError::BadName(_))
        ));
        assert!(matches!(check(&p(&["a"], -1.0)), Err(DcBusError::Aux(_))));
        assert!(matches!(
            check(&p(&["a", "b", "c", "d", "e", "f", "g", "h", "i"], 0.0)),
            Err(DcBusError::TooMany(9))
        ));
        let b = DcBus::new(&p(&["main", "boost"], 0.0), &[1.0, 2.0]).unwrap();
        let names: Vec<&str> = b.input_ports().iter().map(|d| d.name.as_ref()).collect();
        assert!(names.contains(&"boost_max_charge_w"));
        assert_eq!(b.input_ports()[0].arity, Arity::Sum);
        assert_eq!(b.output_ports()[COMBINED + 1].name, "boost_w");
        assert_eq!(b.output_ports()[COMBINED + 1].arity, Arity::One);
    }
}
