//! What every powertrain block provides beyond the DEVS [`Atomic`] interface.

use std::any::Any;

use crate::devs::{Atomic, Time};

use super::ledger::Ledger;
use super::signal::Msg;

/// A powertrain block: an atomic model on [`Msg`] that books its energy flows and exposes
/// values for the time-series recorder.
///
/// `t` arguments are absolute simulation times at or after the block's last transition
/// ([`Simulation::last_time`](crate::devs::Simulation::last_time)); a block extrapolates its
/// state from that transition to `t` without changing itself (piecewise-constant powers: rate ×
/// elapsed time; continuous blocks: integrate a copy of their state).
pub trait Block: Atomic<Msg = Msg> {
    /// Add this block's energy flows from the start of the run up to `t` to `ledger`.
    fn ledger(&self, t: Time, ledger: &mut Ledger);
    /// Push `(column, value)` pairs describing the block at `t` (column names are
    /// `snake_case` with the unit as suffix, e.g. `soc`, `speed_mps`, `power_w`; the recorder
    /// prefixes them with the component name).
    fn probe(&self, _t: Time, _out: &mut Vec<(&'static str, f64)>) {}
}

/// Type-erased access to a [`Block`] stored as `dyn Atomic` in a simulation.
#[derive(Clone, Copy)]
pub struct BlockVtable {
    /// Calls [`Block::ledger`].
    pub ledger: fn(&dyn Any, Time, &mut Ledger),
    /// Calls [`Block::probe`].
    pub probe: fn(&dyn Any, Time, &mut Vec<(&'static str, f64)>),
}

impl BlockVtable {
    /// The vtable of block type `B`.
    pub fn of<B: Block>() -> BlockVtable {
        BlockVtable {
            ledger: |a, t, l| {
                if let Some(b) = a.downcast_ref::<B>() {
                    b.ledger(t, l)
                }
            },
            probe: |a, t, o| {
                if let Some(b) = a.downcast_ref::<B>() {
                    b.probe(t, o)
                }
            },
        }
    }
}
