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
//!   (the terminals' limits summed): what a Controller reads from a single battery.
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
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe};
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

    /// The energy-weighted SOC of the terminals [-].
    pub fn soc(&self) -> f64 {
        let total: f64 = self.terminals.iter().map(|t| t.capacity_j).sum();
        if total > 0.0 {
            self.terminals
                .iter()
                .zip(&self.soc)
                .map(|(t, s)| t.capacity_j * s)
                .sum::<f64>()
                / total
        } else {
            self.soc.iter().sum::<f64>() / self.soc.len().max(1) as f64
        }
    }

    fn update(&mut self) {
        share(
            self.sharing,
            self.demand_w(),
            &self.terminals,
            &mut self.shares,
        );
        let soc = self.soc();
        self.now[0] = soc;
        self.now[1] = self.terminals.iter().map(|t| t.max_discharge_w).sum();
        self.now[2] = self.terminals.iter().map(|t| t.max_charge_w).sum();
        self.now[COMBINED..].copy_from_slice(&self.shares);
        let load: f64 = self.loads.iter().sum();
        let source: f64 = self.sources.iter().sum();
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
    fn input_ports(&self) -> &[PortDecl] {
        &self.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        &self.outputs
    }
    fn ta(&self) -> Duration {
        if self.now != self.emitted {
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
        for (i, (now, was)) in self.now.iter().zip(&self.emitted).enumerate() {
            if now != was {
                out.send(OutPort(i as u32), Msg::Value(*now));
            }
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
    fn describe(_params: &DcBusParams, _vehicle: &mut Vehicle) {}
    fn build(params: &DcBusParams, ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        let caps = params
            .packs
            .iter()
            .map(|p| {
                ctx.vehicle.pack(p).map(|f| f.capacity_j).ok_or_else(|| {
                    let known: Vec<&str> = ctx
                        .vehicle
                        .packs
                        .iter()
                        .map(|n| n.component.as_str())
                        .collect();
                    DcBusError::UnknownPack {
                        name: p.clone(),
                        known: if known.is_empty() {
                            "none".into()
                        } else {
                            known.join(", ")
                        },
                    }
                })
            })
            .collect::<Result<Vec<f64>, DcBusError>>()
            .map_err(BlockError::invalid)?;
        DcBus::new(params, &caps).map_err(BlockError::invalid)
    }
}
