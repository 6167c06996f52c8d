//! Efficiency maps over load fraction: a constant or a piecewise-linear [`EfficiencyMap`]
//! (paper eqs. 8–9 write the efficiencies as functions of the load), on the validated
//! [`Table1D`] of [`crate::table`], clamped outside its grid.
//!
//! ```
//! use evdevs::powertrain::map::EfficiencyMap;
//!
//! // RON forms: `Constant(0.95)` or `Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90])`.
//! let motor: EfficiencyMap = ron::from_str("Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90])")?;
//! assert_eq!(motor.eval(0.25), 0.875);
//! assert_eq!(motor.eval(-1.0), 0.80); // clamped
//! assert!(ron::from_str::<EfficiencyMap>("Constant(1.5)").is_err());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::table::check_efficiency;
/// The table types and their error, at the paths they had before [`crate::table`] existed
/// (`MapError` is [`TableError`]).
pub use crate::table::{Table1D, Table2D, TableError, TableError as MapError};

/// Serde form of [`EfficiencyMap`]: `Constant(0.95)` or `Map(x: [...], eff: [...])`.
#[derive(Serialize, Deserialize)]
#[serde(rename = "EfficiencyMap", deny_unknown_fields)]
enum EfficiencyMapSpec {
    Constant(f64),
    Map { x: Vec<f64>, eff: Vec<f64> },
}

/// An efficiency η ∈ (0, 1] that is either constant or a piecewise-linear function of the load
/// fraction `x` (FASTSim convention: `x = P_out / P_max`, nominally in `[0, 1]`; the grid may
/// extend beyond, and queries outside the grid clamp, so with a grid starting at 0 a negative
/// (regenerating) fraction gets the efficiency at zero load, as in FASTSim 3.1).
///
/// RON: `Constant(0.95)` or `Map(x: [0.0, 0.5, 1.0], eff: [0.80, 0.95, 0.90])`.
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

    /// A map from load fraction `x` [-] (≥ 2 points, strictly increasing, finite) to
    /// efficiency `eff` [-] (each in (0, 1]).
    pub fn map(x: Vec<f64>, eff: Vec<f64>) -> Result<Self, TableError> {
        let t = Table1D::with_names(x, eff, "x", "eff")?;
        for (i, &e) in t.y().iter().enumerate() {
            check_efficiency(|| format!("eff[{i}]"), e)?;
        }
        Ok(EfficiencyMap(Eff::Map(t)))
    }

    /// Efficiency [-] at load fraction `x` [-] (clamped to the grid; NaN for NaN).
    pub fn eval(&self, x: f64) -> f64 {
        match &self.0 {
            Eff::Constant(e) => *e,
            Eff::Map(t) => t.eval(x),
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
            EfficiencyMapSpec::Map { x, eff } => EfficiencyMap::map(x, eff),
        }
    }
}

impl From<EfficiencyMap> for EfficiencyMapSpec {
    fn from(m: EfficiencyMap) -> Self {
        match m.0 {
            Eff::Constant(e) => EfficiencyMapSpec::Constant(e),
            Eff::Map(t) => {
                let (x, eff) = t.into_parts();
                EfficiencyMapSpec::Map { x, eff }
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
}
