//! Efficiency maps over load fraction: a constant or an [`EfficiencyMap`] over a grid of load
//! fractions (paper eqs. 8–9 write the efficiencies as functions of the load), on the
//! validated [`Table1D`] of [`crate::table`]: piecewise linear by default or a step function
//! (`strategy:`, see [`Interpolation`]), clamped outside its grid, or checked at load time to cover
//! the domain its block queries (`extrapolate: Error`, see [`Extrapolate`]).
//!
//! ```
//! use evdevs::powertrain::map::EfficiencyMap;
//!
//! // RON forms: `Constant(0.95)` or `Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90])`,
//! // optionally with `strategy: LeftNearest` (default Linear) and `extrapolate: Error`
//! // (default Clamp).
//! let motor: EfficiencyMap = ron::from_str("Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90])")?;
//! assert_eq!(motor.eval(0.25), 0.875);
//! assert_eq!(motor.eval(-1.0), 0.80); // clamped
//! let steps: EfficiencyMap =
//!     ron::from_str("Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90], strategy: LeftNearest)")?;
//! assert_eq!(steps.eval(0.25), 0.80); // the value at 0.0, the largest grid point ≤ 0.25
//! assert!(ron::from_str::<EfficiencyMap>("Constant(1.5)").is_err());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::table::{check_efficiency, is_default};
/// The table types and their error, at the paths they had before [`crate::table`] existed
/// (`MapError` is [`TableError`]).
pub use crate::table::{
    Extrapolate, Interpolation, Table1D, Table2D, TableError, TableError as MapError, Uncovered,
};

/// Serde form of [`EfficiencyMap`]: `Constant(0.95)` or
/// `Map(x: [...], eff: [...], strategy: ..., extrapolate: ...)`, the last two optional (and
/// left out when they are the defaults).
#[derive(Serialize, Deserialize)]
#[serde(rename = "EfficiencyMap", deny_unknown_fields)]
enum EfficiencyMapSpec {
    Constant(f64),
    Map {
        x: Vec<f64>,
        eff: Vec<f64>,
        #[serde(default, skip_serializing_if = "is_default")]
        strategy: Interpolation,
        #[serde(default, skip_serializing_if = "is_default")]
        extrapolate: Extrapolate,
    },
}

/// An efficiency η ∈ (0, 1] that is either constant or a function of the load fraction `x`
/// (FASTSim convention: `x = P_out / P_max`, nominally in `[0, 1]`; the grid may extend
/// beyond). Between the grid points the map is linear, or a step function by its
/// [`Interpolation`]. Outside the grid it clamps (so with a grid starting at 0 a negative
/// (regenerating) fraction gets the efficiency at zero load, as in FASTSim 3.1), unless
/// `extrapolate: Error`: then the block checks at load time that the grid covers the fractions
/// it queries (`[0, 1]` for a machine, see [`EfficiencyMap::uncovered`]).
///
/// RON: `Constant(0.95)` or `Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90])`, optionally
/// with `strategy: LeftNearest` / `RightNearest` / `Nearest` (default `Linear`) and
/// `extrapolate: Error` (default `Clamp`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "EfficiencyMapSpec", into = "EfficiencyMapSpec")]
pub struct EfficiencyMap(Eff);

#[derive(Clone, Debug, PartialEq)]
enum Eff {
    Constant(f64),
    Map(Table1D),
}

impl EfficiencyMap {
    /// A constant efficiency `eta` [-], which must be in (0, 1].
    pub fn constant(eta: f64) -> Result<Self, TableError> {
        check_efficiency(|| "Constant".into(), eta)?;
        Ok(EfficiencyMap(Eff::Constant(eta)))
    }

    /// A linear, clamped map from load fraction `x` [-] (≥ 2 points, strictly increasing,
    /// finite) to efficiency `eff` [-] (each in (0, 1]); see [`EfficiencyMap::with_strategy`]
    /// and [`EfficiencyMap::with_extrapolate`].
    pub fn map(x: Vec<f64>, eff: Vec<f64>) -> Result<Self, TableError> {
        let t = Table1D::with_names(x, eff, "x", "eff")?;
        for (i, &e) in t.y().iter().enumerate() {
            check_efficiency(|| format!("eff[{i}]"), e)?;
        }
        Ok(EfficiencyMap(Eff::Map(t)))
    }

    /// The map with interpolation `strategy` (a constant is left as it is).
    pub fn with_strategy(self, strategy: Interpolation) -> Self {
        match self.0 {
            Eff::Map(t) => EfficiencyMap(Eff::Map(t.with_strategy(strategy))),
            c => EfficiencyMap(c),
        }
    }

    /// The map with extrapolation rule `extrapolate` (a constant is left as it is: it covers
    /// every domain).
    pub fn with_extrapolate(self, extrapolate: Extrapolate) -> Self {
        match self.0 {
            Eff::Map(t) => EfficiencyMap(Eff::Map(t.with_extrapolate(extrapolate))),
            c => EfficiencyMap(c),
        }
    }

    /// Efficiency [-] at load fraction `x` [-] by the map's strategy (clamped to the grid;
    /// NaN for NaN). Under `extrapolate: Error` an `x` outside the grid is a caller's bug
    /// (see [`Table1D::eval`]).
    pub fn eval(&self, x: f64) -> f64 {
        match &self.0 {
            Eff::Constant(e) => *e,
            Eff::Map(t) => t.eval(x),
        }
    }

    /// The efficiency [-] the map gives for every fraction at or beyond its last grid point
    /// (the constant for a constant map): the map's value as `x → ∞`.
    pub fn last_value(&self) -> f64 {
        match &self.0 {
            Eff::Constant(e) => *e,
            Eff::Map(t) => t.last_value(),
        }
    }

    /// Under `extrapolate: Error`, what of the load-fraction domain `[lo, hi]` the grid does
    /// not cover (`None` if covered, for a constant and for a clamped map).
    pub fn uncovered(&self, lo: f64, hi: f64) -> Option<Uncovered> {
        match &self.0 {
            Eff::Constant(_) => None,
            Eff::Map(t) => t.uncovered(lo, hi),
        }
    }

    /// The value if the map is constant.
    pub fn as_constant(&self) -> Option<f64> {
        match self.0 {
            Eff::Constant(e) => Some(e),
            Eff::Map(_) => None,
        }
    }

    /// The table (`x` = load fraction, `y` = efficiency) if the map is not constant.
    pub fn as_table(&self) -> Option<&Table1D> {
        match &self.0 {
            Eff::Constant(_) => None,
            Eff::Map(t) => Some(t),
        }
    }
}

impl TryFrom<EfficiencyMapSpec> for EfficiencyMap {
    type Error = TableError;
    fn try_from(s: EfficiencyMapSpec) -> Result<Self, TableError> {
        match s {
            EfficiencyMapSpec::Constant(e) => EfficiencyMap::constant(e),
            EfficiencyMapSpec::Map {
                x,
                eff,
                strategy,
                extrapolate,
            } => Ok(EfficiencyMap::map(x, eff)?
                .with_strategy(strategy)
                .with_extrapolate(extrapolate)),
        }
    }
}

impl From<EfficiencyMap> for EfficiencyMapSpec {
    fn from(m: EfficiencyMap) -> Self {
        match m.0 {
            Eff::Constant(e) => EfficiencyMapSpec::Constant(e),
            Eff::Map(t) => {
                let (x, eff, strategy, extrapolate) = t.into_parts();
                EfficiencyMapSpec::Map {
                    x,
                    eff,
                    strategy,
                    extrapolate,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Interpolation is a handful of flops: results must match hand values to rounding.
    const EXACT: f64 = 1e-14;

    #[test]
    fn efficiency_map_eval_and_validation() {
        let c = EfficiencyMap::constant(0.95).unwrap();
        assert_eq!(c.eval(0.3), 0.95);
        assert_eq!(c.as_constant(), Some(0.95));
        assert!(c.as_table().is_none());
        let m = EfficiencyMap::map(vec![0.0, 0.5, 1.0], vec![0.8, 0.95, 0.9]).unwrap();
        assert_relative_eq!(m.eval(0.75), 0.925, max_relative = EXACT);
        assert_eq!(m.eval(-0.2), 0.8);
        assert_eq!(m.eval(2.0), 0.9);
        assert!(m.as_constant().is_none());
        for bad in [0.0, -0.1, 1.0001, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                EfficiencyMap::constant(bad),
                Err(TableError::EfficiencyOutOfRange { .. })
            ));
        }
        assert!(EfficiencyMap::constant(1.0).is_ok());
        let err = EfficiencyMap::map(vec![0.0, 1.0], vec![0.9, 0.0]).unwrap_err();
        assert_eq!(
            err,
            TableError::EfficiencyOutOfRange {
                at: "eff[1]".into(),
                value: 0.0
            }
        );
        assert!(matches!(
            EfficiencyMap::map(vec![0.0], vec![0.9]),
            Err(TableError::TooFewPoints { .. })
        ));
        assert!(matches!(
            EfficiencyMap::map(vec![0.0, 1.0], vec![0.9]),
            Err(TableError::LengthMismatch { ref axis, .. }) if axis == "eff"
        ));
        assert!(matches!(
            EfficiencyMap::map(vec![1.0, 0.0], vec![0.9, 0.9]),
            Err(TableError::NotIncreasing { .. })
        ));
    }

    #[test]
    fn ron_forms_are_validated_with_position() {
        let m: EfficiencyMap = ron::from_str("Constant(0.95)").unwrap();
        assert_eq!(m, EfficiencyMap::constant(0.95).unwrap());
        let m: EfficiencyMap = ron::from_str("Map(x: [0.0, 1.0], eff: [0.9, 0.8])").unwrap();
        assert_relative_eq!(m.eval(0.5), 0.85, max_relative = EXACT);
        // Round trip.
        let back: EfficiencyMap = ron::from_str(&ron::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);

        let err = ron::from_str::<EfficiencyMap>("Map(\n  x: [0.0, 1.0],\n  eff: [0.9, 1.2],\n)")
            .unwrap_err();
        assert!(err.to_string().contains("eff[1] = 1.2"), "{err}");
        assert!(
            err.span.end.line >= 3,
            "span should point into the map: {err}"
        );
        let err =
            ron::from_str::<EfficiencyMap>("Map(x: [0.0, 1.0], eta: [0.9, 0.8])").unwrap_err();
        assert!(err.to_string().contains("eta"), "{err}");
    }

    /// The Bolt motor map gives FASTSim's peak and zero-load (regen) efficiencies.
    #[test]
    fn bolt_motor_map_matches_fastsim() {
        let p = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/vehicles/bev_2020_chevrolet_bolt.json"
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        let floats = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let m = &v["motor"];
        let map = &m["eff_vs_mech_output_power_fraction"];
        let motor =
            EfficiencyMap::map(floats(&map["power_fraction"]), floats(&map["eff"])).unwrap();
        let peak_at = m["at_power_fraction"].as_f64().unwrap();
        assert_relative_eq!(
            motor.eval(peak_at),
            m["peak_eff"].as_f64().unwrap(),
            max_relative = EXACT
        );
        assert_eq!(motor.eval(-0.3), m["eff_at_zero_power"].as_f64().unwrap());
    }

    #[test]
    fn map_strategies_and_rules_in_ron() {
        let text = "Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90], strategy: LeftNearest, \
                    extrapolate: Clamp)";
        let m: EfficiencyMap = ron::from_str(text).unwrap();
        let t = m.as_table().unwrap();
        assert_eq!(
            (t.strategy(), t.extrapolate()),
            (Interpolation::LeftNearest, Extrapolate::Clamp)
        );
        assert_eq!(m.eval(0.25), 0.80);
        assert_eq!(m.eval(0.5), 0.95);
        assert_eq!(m.eval(0.99), 0.95);
        assert_eq!(m.eval(-1.0), 0.80);
        assert_eq!(m.eval(3.0), 0.90);
        assert_eq!(m.last_value(), 0.90);
        // Defaults are left out when written, so files written before read and write the same.
        let back = ron::to_string(&m).unwrap();
        assert!(
            back.contains("strategy:LeftNearest") && !back.contains("extrapolate"),
            "{back}"
        );
        assert_eq!(ron::from_str::<EfficiencyMap>(&back).unwrap(), m);
        let plain = EfficiencyMap::map(vec![0.0, 1.0], vec![0.9, 0.8]).unwrap();
        let plain_text = ron::to_string(&plain).unwrap();
        assert_eq!(plain_text, "Map(x:[0.0,1.0],eff:[0.9,0.8])");
        // Every strategy and rule round-trips.
        for s in [
            Interpolation::RightNearest,
            Interpolation::Nearest,
            Interpolation::Linear,
        ] {
            let m2 = m
                .clone()
                .with_strategy(s)
                .with_extrapolate(Extrapolate::Error);
            let back: EfficiencyMap = ron::from_str(&ron::to_string(&m2).unwrap()).unwrap();
            assert_eq!(back, m2);
        }
        // A constant ignores both and covers every domain.
        let c = EfficiencyMap::constant(0.9)
            .unwrap()
            .with_strategy(Interpolation::Nearest)
            .with_extrapolate(Extrapolate::Error);
        assert_eq!(c, EfficiencyMap::constant(0.9).unwrap());
        assert_eq!(c.uncovered(-5.0, 5.0), None);
        assert_eq!(c.last_value(), 0.9);
        // Unknown names: serde's error with the position; the fields are optional only on Map.
        let err = ron::from_str::<EfficiencyMap>(
            "Map(\n  x: [0.0, 1.0],\n  eff: [0.9, 0.8],\n  strategy: Step,\n)",
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("Step") && err.to_string().contains("LeftNearest"),
            "{err}"
        );
        assert_eq!(err.span.start.line, 4, "{err}");
        assert!(ron::from_str::<EfficiencyMap>("Constant(0.9, strategy: Nearest)").is_err());
    }

    #[test]
    fn map_coverage_under_error() {
        let m = EfficiencyMap::map(vec![0.1, 0.9], vec![0.9, 0.8])
            .unwrap()
            .with_extrapolate(Extrapolate::Error);
        let u = m.uncovered(0.0, 1.0).unwrap();
        assert_eq!(u.grid, [0.1, 0.9]);
        assert!(m.uncovered(0.2, 0.8).is_none());
        let clamped = m.clone().with_extrapolate(Extrapolate::Clamp);
        assert!(clamped.uncovered(0.0, 1.0).is_none());
    }
}
