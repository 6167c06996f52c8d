//! The run summary: a JSON object (the keys external checks rely on, and more) and its
//! human-readable table.
//!
//! [`Summary::new`] takes the raw quantities of a run ([`SummaryInputs`], SI units, with the
//! energy [`Ledger`]) and derives the rest. Key names carry their unit; the §6 keys
//! (`duration_s, distance_km, battery_dc_energy_kwh, battery_wh_per_km, fuel_l,
//! fuel_l_per_100km, soc_initial, soc_final, max_trace_miss_mps, energy_balance_rel_error,
//! events, wall_s`) are a stable contract.
//!
//! Per-distance figures (`battery_wh_per_km`, `fuel_l_per_100km`) are `0` when the distance
//! is not positive (a standstill run), rather than `inf`/`NaN`, which JSON cannot carry.
//! `soc_initial`/`soc_final` are `null` for a vehicle without a battery.
//!
//! A charge-sustaining run (`run::run_charge_sustaining`) adds a `charge_sustaining` object
//! ([`ChargeSustaining`]); the summary of any other run has no such key.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::{write_string_atomic, ReportError};
use crate::powertrain::Ledger;

/// Joules per kilowatt-hour.
pub const J_PER_KWH: f64 = 3.6e6;

/// The raw quantities of a run, in SI units, from which [`Summary::new`] derives the summary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SummaryInputs {
    /// Topology name or file.
    pub topology: String,
    /// Drive cycle name or file.
    pub cycle: String,
    /// Simulated time \[s\].
    pub duration_s: f64,
    /// Distance driven \[m\].
    pub distance_m: f64,
    /// Energy out of the battery terminals, net of regen and charging \[J\] (negative when the
    /// battery ended with more charge than it started with). 0 without a battery.
    pub battery_dc_energy_j: f64,
    /// Fuel burnt \[kg\].
    pub fuel_kg: f64,
    /// Fuel density \[kg/L\], to convert the mass to litres (e.g. 0.745 for gasoline); when not
    /// positive the volume is reported as 0.
    pub fuel_density_kg_per_l: f64,
    /// SOC at the start \[-\], `None` without a battery.
    pub soc_initial: Option<f64>,
    /// SOC at the end \[-\], `None` without a battery.
    pub soc_final: Option<f64>,
    /// Largest |target − actual| speed over the run \[m/s\].
    pub max_trace_miss_mps: f64,
    /// Messages delivered by the DEVS kernel.
    pub events: u64,
    /// Kernel steps (event instants, each zero-time step counted).
    pub steps: u64,
    /// Wall-clock time of the simulation \[s\].
    pub wall_s: f64,
    /// The run's energy ledger \[J\].
    pub ledger: Ledger,
    /// Every battery pack, in model order.
    pub packs: Vec<PackSummary>,
}

/// One battery pack's part of a run (the summary's `packs: [...]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PackSummary {
    /// The pack's model path (`bev_two_pack.boost`).
    pub name: String,
    /// SOC at the start [-].
    pub soc_initial: f64,
    /// SOC at the end [-].
    pub soc_final: f64,
    /// Chemical energy released, net \[kWh\].
    pub chemical_kwh: f64,
    /// Losses \[kWh\].
    pub loss_kwh: f64,
    /// Terminal (DC) energy delivered, net \[kWh\].
    pub dc_energy_kwh: f64,
}

/// Something about a run that its figures alone do not say: an energy store emptied, demand
/// went unserved (the summary's `warnings: [...]`, a line each on stderr and in the human
/// table; `evdevs run --strict` makes any an error).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Warning {
    /// A stable identifier: `battery_depleted`, `unserved_energy`, `fuel_exhausted`.
    pub code: &'static str,
    /// What happened, for a reader.
    pub message: String,
    /// When it happened \[s\] (the first sample at which it was seen), when known.
    pub time_s: Option<f64>,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// How a charge-sustaining run got to its figures: the summary's `charge_sustaining: {…}`,
/// present only for such a run (`evdevs run --charge-sustaining`). The summary's other figures
/// are those of the last repetition.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChargeSustaining {
    /// Repetitions of the cycle run, the last one included.
    pub repetitions: usize,
    /// Whether the last repetition met the criterion `|battery_to_fuel| < tolerance`.
    pub converged: bool,
    /// The last repetition's net battery chemical energy over its fuel energy \[-\] (positive:
    /// the battery gave energy); `null` if it burnt no fuel but its battery gave or took some.
    pub battery_to_fuel: f64,
    /// The criterion's tolerance on `|battery_to_fuel|` \[-\] (FASTSim's 0.005; in the
    /// human line, not serialized).
    #[serde(skip)]
    pub tolerance: f64,
    /// The SOC the first repetition started from \[-\] (the file's), `null` without a battery.
    pub soc_start: Option<f64>,
}

/// The run summary. Serialized as one JSON object ([`Summary::to_json_pretty`]); the field
/// order is the key order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Topology name or file.
    pub topology: String,
    /// Drive cycle name or file.
    pub cycle: String,
    /// Simulated time \[s\].
    pub duration_s: f64,
    /// Distance driven \[km\].
    pub distance_km: f64,
    /// Mean speed over the run \[km/h\] (0 for a zero-length run).
    pub average_speed_kmh: f64,
    /// Energy out of the battery terminals, net of regen \[kWh\].
    pub battery_dc_energy_kwh: f64,
    /// `battery_dc_energy_kwh` per distance \[Wh/km\]; 0 when the distance is not positive.
    pub battery_wh_per_km: f64,
    /// Fuel burnt \[L\].
    pub fuel_l: f64,
    /// Fuel burnt \[kg\].
    pub fuel_kg: f64,
    /// Fuel per distance \[L/100 km\]; 0 when the distance is not positive.
    pub fuel_l_per_100km: f64,
    /// SOC at the start \[-\] (`null` without a battery).
    pub soc_initial: Option<f64>,
    /// SOC at the end \[-\] (`null` without a battery).
    pub soc_final: Option<f64>,
    /// Largest |target − actual| speed \[m/s\]: the Driver's own measure, or the largest
    /// difference of the series' `target_mps` and `speed_mps` at the samples if larger (a
    /// pedal override, a vehicle that cannot keep up between the Driver's speed updates).
    pub max_trace_miss_mps: f64,
    /// Ledger balance error `|sources − sinks| / max(|sources|, |sinks|, 1 J)` \[-\].
    pub energy_balance_rel_error: f64,
    /// Road work over sources \[-\].
    pub tank_to_wheel_efficiency: f64,
    /// Ledger sources: fuel + battery chemical \[kWh\].
    pub energy_sources_kwh: f64,
    /// Ledger sinks and store changes \[kWh\].
    pub energy_sinks_kwh: f64,
    /// Every ledger entry \[kWh\], keyed by the [`Ledger`] field name.
    pub energy_kwh: BTreeMap<String, f64>,
    /// Messages delivered by the DEVS kernel.
    pub events: u64,
    /// Kernel steps (event instants, each zero-time step counted).
    pub steps: u64,
    /// Wall-clock time of the simulation \[s\].
    pub wall_s: f64,
    /// Every battery pack: SOC, chemical energy, losses, DC energy.
    pub packs: Vec<PackSummary>,
    /// What the run warns about (empty for a run that went as the cycle asked).
    pub warnings: Vec<Warning>,
    /// How a charge-sustaining run converged (not serialized for any other run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub charge_sustaining: Option<ChargeSustaining>,
    /// The ledger in joules, for [`Summary::human_table`] (not serialized; see `energy_kwh`).
    #[serde(skip)]
    pub ledger: Ledger,
}

impl ChargeSustaining {
    /// The human table's line: `charge-sustaining: 3 repetitions of the cycle from SOC
    /// 0.5500, converged: net battery energy +0.120 % of the fuel energy (tolerance 0.5 %)`.
    pub fn line(&self) -> String {
        let Some(soc) = self.soc_start else {
            return "charge-sustaining: no battery, one run of the cycle".to_string();
        };
        let from = format!(" from SOC {soc:.4}");
        format!(
            "charge-sustaining: {} repetition{} of the cycle{from}, {}: net battery energy {:+.3} % \
             of the fuel energy (tolerance {} %)",
            self.repetitions,
            if self.repetitions == 1 { "" } else { "s" },
            if self.converged {
                "converged"
            } else {
                "NOT converged"
            },
            self.battery_to_fuel * 100.0,
            self.tolerance * 100.0,
        )
    }
}

/// `num / den`, or 0 when `den` is not a positive finite number.
fn per(num: f64, den: f64) -> f64 {
    if den > 0.0 && den.is_finite() {
        num / den
    } else {
        0.0
    }
}

/// The ledger's entries in kWh, keyed by field name.
fn ledger_kwh(l: &Ledger) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    if let Ok(serde_json::Value::Object(obj)) = serde_json::to_value(l) {
        for (k, v) in obj {
            if let Some(j) = v.as_f64() {
                m.insert(k, j / J_PER_KWH);
            }
        }
    }
    m
}

/// Ledger rows of the human table: label and value \[J\], in the ledger's order.
fn ledger_rows(l: &Ledger) -> [(&'static str, f64); 20] {
    [
        ("fuel (chemical)", l.fuel),
        ("battery (chemical, net)", l.battery_chemical_out),
        ("engine loss", l.engine_loss),
        ("generator loss", l.generator_loss),
        ("DC/DC loss", l.dcdc_loss),
        ("inverter loss", l.inverter_loss),
        ("motor loss", l.motor_loss),
        ("battery loss", l.battery_loss),
        ("driveline loss", l.driveline_loss),
        ("aerodynamic drag", l.aero),
        ("rolling resistance", l.rolling),
        ("grade (potential)", l.grade),
        ("friction brakes", l.brakes),
        ("auxiliaries", l.aux),
        ("tyre slip", l.slip),
        ("kinetic energy change", l.kinetic_change),
        ("RC branch storage change", l.rc_storage_change),
        ("DC bus residual", l.bus_residual),
        ("other sources", l.other_source),
        ("other losses", l.other_loss),
    ]
}

impl Summary {
    /// Derives the summary from the raw quantities: unit conversions, per-distance figures
    /// (0 for a non-positive distance), the ledger's balance error, efficiency and kWh map.
    pub fn new(i: SummaryInputs) -> Self {
        let distance_km = i.distance_m / 1000.0;
        let battery_dc_energy_kwh = i.battery_dc_energy_j / J_PER_KWH;
        let fuel_l = per(i.fuel_kg, i.fuel_density_kg_per_l);
        Summary {
            average_speed_kmh: per(distance_km, i.duration_s / 3600.0),
            battery_wh_per_km: per(battery_dc_energy_kwh * 1000.0, distance_km),
            fuel_l_per_100km: per(fuel_l * 100.0, distance_km),
            energy_balance_rel_error: i.ledger.balance_rel_error(),
            tank_to_wheel_efficiency: i.ledger.tank_to_wheel_efficiency(),
            energy_sources_kwh: i.ledger.sources() / J_PER_KWH,
            energy_sinks_kwh: i.ledger.sinks() / J_PER_KWH,
            energy_kwh: ledger_kwh(&i.ledger),
            topology: i.topology,
            cycle: i.cycle,
            duration_s: i.duration_s,
            distance_km,
            battery_dc_energy_kwh,
            fuel_l,
            fuel_kg: i.fuel_kg,
            soc_initial: i.soc_initial,
            soc_final: i.soc_final,
            max_trace_miss_mps: i.max_trace_miss_mps,
            events: i.events,
            steps: i.steps,
            wall_s: i.wall_s,
            packs: i.packs,
            warnings: Vec::new(),
            charge_sustaining: None,
            ledger: i.ledger,
        }
    }

    /// The summary as pretty-printed JSON (non-finite numbers become `null`).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// Writes [`Summary::to_json_pretty`] (plus a final newline) to `path` atomically.
    pub fn write_json_file(&self, path: impl AsRef<Path>) -> Result<(), ReportError> {
        let mut s = self.to_json_pretty()?;
        s.push('\n');
        write_string_atomic(path, &s)
    }

    /// A human-readable, aligned table for stdout, in sections (trip, energy, battery, fuel,
    /// balance); every row has its unit. Ledger entries that are exactly zero are left out.
    pub fn human_table(&self) -> String {
        const LABEL: usize = 28;
        const VALUE: usize = 14;
        let mut out = String::new();
        let _ = writeln!(out, "evdevs run: {} on {}", self.topology, self.cycle);
        for w in &self.warnings {
            let _ = writeln!(out, "warning: {w}");
        }
        if let Some(c) = &self.charge_sustaining {
            let _ = writeln!(out, "{}", c.line());
        }
        let section = |out: &mut String, name: &str| {
            let _ = writeln!(out, "\n{name}");
            let _ = writeln!(out, "  {}", "-".repeat(LABEL + VALUE + 8));
        };
        let row = |out: &mut String, label: &str, value: String, unit: &str| {
            let _ = writeln!(out, "  {label:<LABEL$}{value:>VALUE$}  {unit}");
        };
        let f = |v: f64, prec: usize| format!("{v:.prec$}");
        let opt = |v: Option<f64>, prec: usize| v.map_or_else(|| "n/a".to_string(), |v| f(v, prec));

        section(&mut out, "trip");
        row(&mut out, "duration", f(self.duration_s, 1), "s");
        row(&mut out, "distance", f(self.distance_km, 3), "km");
        row(
            &mut out,
            "average speed",
            f(self.average_speed_kmh, 2),
            "km/h",
        );
        row(
            &mut out,
            "max trace miss",
            f(self.max_trace_miss_mps, 3),
            "m/s",
        );

        section(&mut out, "energy");
        for (label, j) in ledger_rows(&self.ledger) {
            if j != 0.0 {
                row(&mut out, label, f(j / J_PER_KWH, 4), "kWh");
            }
        }
        row(&mut out, "sources", f(self.energy_sources_kwh, 4), "kWh");
        row(
            &mut out,
            "sinks + store changes",
            f(self.energy_sinks_kwh, 4),
            "kWh",
        );
        row(
            &mut out,
            "tank-to-wheel efficiency",
            f(self.tank_to_wheel_efficiency * 100.0, 2),
            "%",
        );

        section(&mut out, "battery");
        row(
            &mut out,
            "DC energy out (net)",
            f(self.battery_dc_energy_kwh, 4),
            "kWh",
        );
        row(
            &mut out,
            "DC consumption",
            f(self.battery_wh_per_km, 1),
            "Wh/km",
        );
        row(&mut out, "SOC initial", opt(self.soc_initial, 4), "-");
        row(&mut out, "SOC final", opt(self.soc_final, 4), "-");
        if self.packs.len() > 1 {
            for p in &self.packs {
                let name = p.name.rsplit('.').next().unwrap_or(&p.name);
                row(
                    &mut out,
                    &format!("{name}: SOC"),
                    format!("{:.4} → {:.4}", p.soc_initial, p.soc_final),
                    "-",
                );
                row(
                    &mut out,
                    &format!("{name}: DC energy out"),
                    f(p.dc_energy_kwh, 4),
                    "kWh",
                );
            }
        }

        section(&mut out, "fuel");
        row(&mut out, "fuel used", f(self.fuel_l, 3), "L");
        row(&mut out, "fuel mass", f(self.fuel_kg, 3), "kg");
        row(
            &mut out,
            "fuel consumption",
            f(self.fuel_l_per_100km, 2),
            "L/100km",
        );

        section(&mut out, "balance");
        row(
            &mut out,
            "energy balance rel. error",
            format!("{:.3e}", self.energy_balance_rel_error),
            "-",
        );
        row(&mut out, "messages", self.events.to_string(), "-");
        row(&mut out, "kernel steps", self.steps.to_string(), "-");
        row(&mut out, "wall time", f(self.wall_s, 3), "s");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> SummaryInputs {
        SummaryInputs {
            topology: "bev_sedan".into(),
            cycle: "udds".into(),
            duration_s: 1369.0,
            distance_m: 11_990.0,
            battery_dc_energy_j: 1.8e6 * 1.199, // 0.5995 kWh → 50 Wh/km
            fuel_kg: 0.745 * 0.8,               // 0.8 L
            fuel_density_kg_per_l: 0.745,
            soc_initial: Some(0.9),
            soc_final: Some(0.87),
            max_trace_miss_mps: 0.25,
            events: 123_456,
            steps: 7890,
            wall_s: 0.042,
            ledger: Ledger {
                battery_chemical_out: 3.6e6,
                motor_loss: 0.4e6,
                aero: 1.2e6,
                rolling: 1.0e6,
                brakes: 1.0e6,
                ..Ledger::default()
            },
            packs: Vec::new(),
        }
    }

    #[test]
    fn derived_quantities() {
        let s = Summary::new(inputs());
        assert!((s.distance_km - 11.99).abs() < 1e-12);
        assert!((s.battery_dc_energy_kwh - 0.5995).abs() < 1e-12);
        assert!(
            (s.battery_wh_per_km - 50.0).abs() < 1e-9,
            "{}",
            s.battery_wh_per_km
        );
        assert!((s.fuel_l - 0.8).abs() < 1e-12);
        assert!((s.fuel_l_per_100km - 0.8 / 11.99 * 100.0).abs() < 1e-9);
        assert!((s.average_speed_kmh - 11.99 / (1369.0 / 3600.0)).abs() < 1e-9);
        assert_eq!(s.energy_balance_rel_error, 0.0);
        assert!((s.tank_to_wheel_efficiency - 2.2 / 3.6).abs() < 1e-12);
        assert!((s.energy_kwh["battery_chemical_out"] - 1.0).abs() < 1e-12);
        assert!((s.energy_kwh["aero"] - 1.2 / 3.6).abs() < 1e-12);
        assert_eq!(s.energy_kwh.len(), 22);
        assert!((s.energy_sources_kwh - 1.0).abs() < 1e-12);
    }

    #[test]
    fn zero_distance_gives_zero_per_distance_figures() {
        let s = Summary::new(SummaryInputs {
            distance_m: 0.0,
            duration_s: 0.0,
            fuel_density_kg_per_l: 0.0,
            ..inputs()
        });
        assert_eq!(s.battery_wh_per_km, 0.0);
        assert_eq!(s.fuel_l_per_100km, 0.0);
        assert_eq!(s.average_speed_kmh, 0.0);
        assert_eq!(s.fuel_l, 0.0);
        let json = s.to_json_pretty().unwrap();
        assert!(!json.contains("null") && !json.contains("inf") && !json.contains("NaN"));
    }

    #[test]
    fn json_has_all_design_keys() {
        let s = Summary::new(inputs());
        let v: serde_json::Value = serde_json::from_str(&s.to_json_pretty().unwrap()).unwrap();
        for key in [
            "duration_s",
            "distance_km",
            "battery_dc_energy_kwh",
            "battery_wh_per_km",
            "fuel_l",
            "fuel_l_per_100km",
            "soc_initial",
            "soc_final",
            "max_trace_miss_mps",
            "energy_balance_rel_error",
            "events",
            "wall_s",
            "topology",
            "cycle",
            "fuel_kg",
            "tank_to_wheel_efficiency",
            "steps",
            "energy_kwh",
        ] {
            assert!(v.get(key).is_some(), "missing key {key}");
        }
        assert_eq!(v["events"], 123_456);
        assert_eq!(v["soc_final"], 0.87);
        assert!(v["energy_kwh"]["motor_loss"].is_number());
        assert!(v.get("ledger").is_none());

        let no_battery = Summary::new(SummaryInputs {
            soc_initial: None,
            soc_final: None,
            ..inputs()
        });
        let v: serde_json::Value =
            serde_json::from_str(&no_battery.to_json_pretty().unwrap()).unwrap();
        assert!(v["soc_initial"].is_null() && v["soc_final"].is_null());

        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("summary.json");
        s.write_json_file(&p).unwrap();
        let back: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(back["distance_km"], 11.99);
    }

    #[test]
    fn charge_sustaining_is_serialized_only_when_present() {
        let plain = Summary::new(inputs());
        let json = plain.to_json_pretty().unwrap();
        assert!(!json.contains("charge_sustaining"), "{json}");
        assert!(!plain.human_table().contains("charge-sustaining"));
        let mut s = plain.clone();
        s.charge_sustaining = Some(ChargeSustaining {
            repetitions: 4,
            converged: true,
            battery_to_fuel: -0.0012,
            tolerance: 0.005,
            soc_start: Some(0.55),
        });
        let v: serde_json::Value = serde_json::from_str(&s.to_json_pretty().unwrap()).unwrap();
        let c = &v["charge_sustaining"];
        assert_eq!(c["repetitions"], 4);
        assert_eq!(c["converged"], true);
        assert_eq!(c["battery_to_fuel"], -0.0012);
        assert_eq!(c["soc_start"], 0.55);
        // Everything else is as in the plain summary.
        let mut rest = v.as_object().unwrap().clone();
        rest.remove("charge_sustaining");
        let plain: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(serde_json::Value::Object(rest), plain);
        let t = s.human_table();
        assert!(
            t.contains("charge-sustaining: 4 repetitions of the cycle from SOC 0.5500, converged: net battery energy -0.120 % of the fuel energy (tolerance 0.5 %)"),
            "{t}"
        );
        if let Some(c) = &mut s.charge_sustaining {
            (c.converged, c.soc_start, c.battery_to_fuel) = (false, None, f64::INFINITY);
        }
        let v: serde_json::Value = serde_json::from_str(&s.to_json_pretty().unwrap()).unwrap();
        assert!(v["charge_sustaining"]["battery_to_fuel"].is_null());
        assert!(s.human_table().contains("charge-sustaining: no battery"));
    }

    #[test]
    fn human_table_has_sections_units_and_numbers() {
        let s = Summary::new(inputs());
        let t = s.human_table();
        for needle in [
            "bev_sedan",
            "udds",
            "trip",
            "energy",
            "battery",
            "fuel",
            "balance",
            "1369.0  s",
            "11.990  km",
            "50.0  Wh/km",
            "0.9000  -",
            "0.8700  -",
            "0.800  L",
            "6.67  L/100km",
            "0.250  m/s",
            "123456  -",
            "1.0000  kWh",
            "0.000e0  -",
        ] {
            assert!(t.contains(needle), "missing {needle:?} in\n{t}");
        }
        assert!(
            !t.contains("engine loss"),
            "zero ledger rows are omitted\n{t}"
        );
        // Aligned: every data row has its value right-aligned in the same column.
        for l in t
            .lines()
            .filter(|l| l.starts_with("  ") && !l.contains("---"))
        {
            assert_eq!(&l[2 + 28 + 14..2 + 28 + 16], "  ", "misaligned: {l:?}");
        }
        let nb = Summary::new(SummaryInputs {
            soc_initial: None,
            ..inputs()
        });
        assert!(nb.human_table().contains("n/a  -"));
    }
}
