//! The energy ledger: every energy flow of a run, in joules.
//!
//! Sources are the fuel's chemical energy and the battery's chemical energy; they end up as
//! losses, as work against the road, as aux consumption, or in the stores (kinetic energy and
//! height). The run's balance is
//!
//! ```text
//!   fuel + battery_chemical_out + unserved + regen_shortfall + bus_residual + other_source
//!     = engine_loss + generator_loss + dcdc_loss + inverter_loss + motor_loss + battery_loss
//!     + driveline_loss + aero + rolling + grade + brakes + aux + slip + Δkinetic
//!     + rc_storage_change + other_loss
//! ```
//!
//! and [`Ledger::balance_rel_error`] is `|lhs − rhs| / max(|lhs|, |rhs|, 1 J)`. Each block books
//! its own flows; piecewise-constant powers are booked exactly (power × elapsed time), continuous
//! ones are integrated as extra states of the block's ODE, with the same steps as the physics.

use serde::Serialize;

/// Energy flows of a run \[J\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Ledger {
    /// Fuel chemical energy consumed \[J\].
    pub fuel: f64,
    /// Battery chemical energy released, net of charging \[J\] (negative when it ends fuller).
    pub battery_chemical_out: f64,
    /// Terminal energy requested from the battery beyond what it could deliver \[J\]. Counted
    /// as a source so the balance closes; non-zero means loads ran past the battery's limits
    /// (an empty battery with the aux load still on, say) and is reported in the summary.
    pub unserved: f64,
    /// Regenerative shaft energy the wheels could not give up \[J\]: a regeneration power held
    /// where no tyre force can sustain it (below the Wheels' `v_min`, beyond the traction limit,
    /// at standstill). It is energy the model *created* (the motor and battery book it, the
    /// vehicle never lost it), so it is counted as a source and reported by name; the Wheels emit
    /// a state event and the Controller re-plans at the onset, which keeps it at 0 or at the
    /// event-location level (see `powertrain::wheels`). Non-zero beyond rounding is a defect.
    pub regen_shortfall: f64,
    /// Power the DC buses handed their loads beyond what their sources and packs gave them
    /// \[J\] (0 to rounding: a bus balances its flows at every instant). Counted as a source.
    pub bus_residual: f64,
    /// Engine losses: fuel power minus shaft power \[J\].
    pub engine_loss: f64,
    /// Generator losses \[J\].
    pub generator_loss: f64,
    /// DC/DC converter losses \[J\].
    pub dcdc_loss: f64,
    /// Inverter losses \[J\].
    pub inverter_loss: f64,
    /// Motor losses, motoring and regenerating \[J\].
    pub motor_loss: f64,
    /// Battery losses: efficiency, I²R and RC branch \[J\].
    pub battery_loss: f64,
    /// Driveline (transmission) losses \[J\].
    pub driveline_loss: f64,
    /// Work against aerodynamic drag \[J\].
    pub aero: f64,
    /// Work against rolling resistance \[J\].
    pub rolling: f64,
    /// Work against gravity on grades: potential energy gained \[J\].
    pub grade: f64,
    /// Friction brakes \[J\].
    pub brakes: f64,
    /// Auxiliary loads \[J\].
    pub aux: f64,
    /// Tractive power the tyres could not pass on (launch below the minimum speed, traction
    /// limit) \[J\].
    pub slip: f64,
    /// Change of the vehicle's kinetic energy (rotating masses included) \[J\].
    pub kinetic_change: f64,
    /// Energy stored in the battery's RC branch at the end minus at the start \[J\].
    pub rc_storage_change: f64,
    /// Energy entering the vehicle other than fuel and battery \[J\]: booked by blocks
    /// outside the built-in set (a solar roof, an external charger).
    pub other_source: f64,
    /// Losses of blocks outside the built-in set \[J\] (a DC/DC converter's, say).
    pub other_loss: f64,
}

/// Which side of the balance a [`Ledger`] entry is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Energy entering the vehicle (fuel, battery chemical, …).
    Source,
    /// Losses, road work, aux and store changes.
    Sink,
}

impl Ledger {
    /// Every entry as (field name, side, value \[J\]), sources first, in the order of the
    /// balance in the [module docs](self).
    pub fn terms(&self) -> [(&'static str, Side, f64); 22] {
        use Side::{Sink, Source};
        [
            ("fuel", Source, self.fuel),
            ("battery_chemical_out", Source, self.battery_chemical_out),
            ("unserved", Source, self.unserved),
            ("regen_shortfall", Source, self.regen_shortfall),
            ("bus_residual", Source, self.bus_residual),
            ("other_source", Source, self.other_source),
            ("engine_loss", Sink, self.engine_loss),
            ("generator_loss", Sink, self.generator_loss),
            ("dcdc_loss", Sink, self.dcdc_loss),
            ("inverter_loss", Sink, self.inverter_loss),
            ("motor_loss", Sink, self.motor_loss),
            ("battery_loss", Sink, self.battery_loss),
            ("driveline_loss", Sink, self.driveline_loss),
            ("aero", Sink, self.aero),
            ("rolling", Sink, self.rolling),
            ("grade", Sink, self.grade),
            ("brakes", Sink, self.brakes),
            ("aux", Sink, self.aux),
            ("slip", Sink, self.slip),
            ("kinetic_change", Sink, self.kinetic_change),
            ("rc_storage_change", Sink, self.rc_storage_change),
            ("other_loss", Sink, self.other_loss),
        ]
    }
    /// Sources: fuel and battery chemical energy, and what else entered \[J\].
    pub fn sources(&self) -> f64 {
        self.fuel
            + self.battery_chemical_out
            + self.unserved
            + self.regen_shortfall
            + self.bus_residual
            + self.other_source
    }
    /// Sinks and store changes \[J\].
    pub fn sinks(&self) -> f64 {
        self.engine_loss
            + self.generator_loss
            + self.dcdc_loss
            + self.inverter_loss
            + self.motor_loss
            + self.battery_loss
            + self.driveline_loss
            + self.aero
            + self.rolling
            + self.grade
            + self.brakes
            + self.aux
            + self.slip
            + self.kinetic_change
            + self.rc_storage_change
            + self.other_loss
    }
    /// `|sources − sinks| / max(|sources|, |sinks|, 1 J)`.
    pub fn balance_rel_error(&self) -> f64 {
        let (a, b) = (self.sources(), self.sinks());
        (a - b).abs() / a.abs().max(b.abs()).max(1.0)
    }
    /// Tank-to-wheel efficiency: work delivered to the road (aero + rolling + grade) over the
    /// sources; ≤ 1 by construction.
    pub fn tank_to_wheel_efficiency(&self) -> f64 {
        let s = self.sources();
        if s > 0.0 {
            (self.aero + self.rolling + self.grade) / s
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balance_of_a_closed_ledger_is_zero_and_of_an_open_one_is_not() {
        let mut l = Ledger {
            fuel: 100.0,
            engine_loss: 70.0,
            aero: 20.0,
            rolling: 10.0,
            ..Ledger::default()
        };
        assert_eq!(l.balance_rel_error(), 0.0);
        assert!((l.tank_to_wheel_efficiency() - 0.3).abs() < 1e-12);
        l.aero = 25.0;
        assert!((l.balance_rel_error() - 5.0 / 105.0).abs() < 1e-12);
        // What other blocks book counts: 5 J from a solar roof, 3 J lost in a converter.
        l.other_source = 8.0;
        l.other_loss = 3.0;
        assert_eq!(l.balance_rel_error(), 0.0);
        // The terms are the balance, side by side.
        let side = |s: Side| -> f64 { l.terms().iter().filter(|t| t.1 == s).map(|t| t.2).sum() };
        assert_eq!(
            (side(Side::Source), side(Side::Sink)),
            (l.sources(), l.sinks())
        );
        let names: Vec<_> = l.terms().iter().map(|t| t.0).collect();
        let json = serde_json::to_value(l).unwrap();
        assert_eq!(
            names.len(),
            json.as_object().unwrap().len(),
            "every field is a term"
        );
        assert!(names.iter().all(|n| json.get(n).is_some()));
    }
}
