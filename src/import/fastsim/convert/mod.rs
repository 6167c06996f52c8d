//! FASTSim's vehicle, field by field, into an evdevs topology: the blocks of
//! `models/bev_bolt.ron` (BEV), `models/hev_prius.ron` (HEV) and `models/conv_fusion.ron`
//! (Conv), with the same conventions and numerics, so that importing those three vehicles
//! gives the bundled models' results.

mod components;
mod control;

use std::path::Path;

use super::error::ImportError;
use super::locate::locate;
use super::schema::{
    AuxControl, Cabin, Chassis, ConvControl, DriveType, Em, Extrapolate, Fc, FcThermal, Fs,
    HevControl, Hvac, Interp1, Interp2, PowertrainType, Res, ResEff, ResThermal, Rgwdb, StepSide,
    Strategy1, Strategy2, Vehicle, Year,
};
use super::write::{list, num, Text};
use super::{ImportOptions, Imported, Powertrain};
use components::{battery, engine, fuel_tank, motor, wheels};
use control::{conv_controller, hev_controller};

/// FASTSim's air density \[kg/m³\] at its default elevation (180 m) and 22 °C
/// (`Air::get_density`), which it uses when the cycle gives no elevation.
pub(super) const AIR_DENSITY_KG_M3: f64 = 1.1728476932776806;
/// The battery temperature \[°C\] FASTSim starts at and evdevs reads tables at.
const BATTERY_TEMPERATURE_C: f64 = 22.0;
/// FASTSim's default temperatures \[K\] (ambient, cabin, set points, thermal states).
const DEFAULT_TEMPERATURE_K: f64 = 295.15;
/// FASTSim's gravity \[m/s²\].
const G_MPS2: f64 = 9.8;
/// FASTSim's gasoline lower heating value \[J/kg\] when the file gives none.
const GASOLINE_LHV_J_PER_KG: f64 = 43.2e6;

/// The conversion's context: the text (to locate fields), the file, and the notes gathered.
struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
    left_out: Vec<String>,
}

impl Ctx<'_> {
    /// The field's line and column; for a missing field, its parent's (the nearest key of the
    /// path that is in the file).
    fn at(&self, keys: &[&str]) -> (usize, usize) {
        (1..=keys.len())
            .rev()
            .find_map(|n| locate(self.text, &keys[..n]))
            .unwrap_or((0, 0))
    }

    fn unsupported(&self, keys: &[&str], what: &str, hint: &str) -> ImportError {
        let (line, col) = self.at(keys);
        ImportError::Unsupported {
            path: self.path.to_path_buf(),
            line,
            col,
            field: keys.join("."),
            what: what.to_string(),
            hint: hint.to_string(),
        }
    }

    fn invalid(&self, keys: &[&str], value: impl ToString, requirement: &str) -> ImportError {
        let (line, col) = self.at(keys);
        ImportError::Invalid {
            path: self.path.to_path_buf(),
            line,
            col,
            field: keys.join("."),
            value: value.to_string(),
            requirement: requirement.to_string(),
        }
    }

    /// `x`, if finite and `> 0` (`strict`) or `≥ 0`.
    fn positive(&self, keys: &[&str], x: f64, strict: bool) -> Result<f64, ImportError> {
        let ok = x.is_finite() && if strict { x > 0.0 } else { x >= 0.0 };
        if ok {
            Ok(x)
        } else {
            Err(self.invalid(
                keys,
                x,
                if strict {
                    "must be finite and > 0"
                } else {
                    "must be finite and ≥ 0"
                },
            ))
        }
    }

    /// A required optional field.
    fn given(&self, keys: &[&str], x: Option<f64>) -> Result<f64, ImportError> {
        match x {
            Some(v) if v.is_finite() => Ok(v),
            Some(v) => Err(self.invalid(keys, v, "must be finite")),
            None => Err(self.invalid(keys, "~", "FASTSim needs this value; give a number")),
        }
    }

    fn note(&mut self, s: impl Into<String>) {
        self.left_out.push(s.into());
    }
}

/// The whole conversion.
pub(super) fn convert(
    v: &Vehicle,
    text: &str,
    path: &Path,
    opts: &ImportOptions,
) -> Result<Imported, ImportError> {
    let mut cx = Ctx {
        text,
        path,
        left_out: Vec::new(),
    };
    let (powertrain, pt_key) = match &v.pt_type {
        PowertrainType::Bev(_) => (Powertrain::Bev, "BEV"),
        PowertrainType::Hev(_) => (Powertrain::Hev, "HEV"),
        PowertrainType::Conv(_) => (Powertrain::Conv, "Conv"),
        PowertrainType::Phev(_) => return Err(cx.unsupported(
            &["pt_type", "PHEV"],
            "a plug-in hybrid",
            "evdevs imports BEV, HEV and Conv vehicles; build a PHEV from models/hev_prius.ron \
                 with a larger battery and a charge-depleting strategy",
        )),
        PowertrainType::FuelCell(_) => {
            return Err(cx.unsupported(
                &["pt_type"],
                "a fuel-cell vehicle",
                "evdevs imports BEV, HEV and Conv vehicles",
            ))
        }
    };
    let name = topology_name(&v.name);
    let mass = vehicle_mass(&cx, v)?;
    thermal_notes(&mut cx, v, opts)?;
    let mut body = Text::default();
    body.line(0, "(");
    body.line(1, &format!("name: {:?},", name));
    body.line(1, &format!("description: {:?},", describe(v, powertrain)));
    if let Some(year) = model_year(&cx, v)? {
        body.comment(1, "FASTSim `year`: picks the EPA label's adjustment coefficients (2008 before 2017, else 2017).");
        body.line(1, &format!("model_year: Some({year}),"));
    }
    body.line(1, "components: [");
    let initial_soc = match &v.pt_type {
        PowertrainType::Bev(b) => {
            let soc = b.res.max_soc;
            body.comment(2, "Cycle follower; lookahead_s = the Wheels' sample period (the demand is re-planned at every 1 s speed sample), as models/bev_bolt.ron.");
            body.comment(2, "kp = 0.5/s: half the speed error corrected per 1 s plan (kp x lookahead = 1 swings undamped after a grip-limited launch).");
            body.line(2, "(\"driver\", Driver((lookahead_s: 1.0, kp: 0.5))),");
            road(&mut body);
            body.line(2, "(\"controller\", Controller((strategy: Bev))),");
            motor(&mut body, &cx, &b.em, pt_key)?;
            inverter(&mut body);
            battery(
                &mut body,
                &cx,
                &b.res,
                pt_key,
                soc,
                v.pwr_aux_base_watts,
                true,
            )?;
            wheels(
                &mut body,
                &cx,
                &v.chassis,
                mass,
                b.transmission.eff_interp,
                pt_key,
                true,
            )?;
            Some(soc)
        }
        PowertrainType::Hev(h) => {
            let soc = 0.5 * (h.res.min_soc + h.res.max_soc);
            body.line(2, "(\"driver\", Driver(())),");
            road(&mut body);
            hev_controller(&mut body, &mut cx, h)?;
            engine(&mut body, &mut cx, &h.fc, pt_key, 0.0, false)?;
            fuel_tank(&mut body, &cx, &h.fs, pt_key)?;
            motor(&mut body, &cx, &h.em, pt_key)?;
            inverter(&mut body);
            if let Some(AuxControl::AuxOnFcPriority) = h.aux_cntrl {
                return Err(cx.unsupported(
                    &["pt_type", "HEV", "aux_cntrl"],
                    "AuxOnFcPriority (the aux load on the engine first)",
                    "evdevs draws an HEV's aux load from the battery (AuxOnResPriority)",
                ));
            }
            battery(
                &mut body,
                &cx,
                &h.res,
                pt_key,
                soc,
                v.pwr_aux_base_watts,
                false,
            )?;
            wheels(
                &mut body,
                &cx,
                &v.chassis,
                mass,
                h.transmission.eff_interp,
                pt_key,
                false,
            )?;
            Some(soc)
        }
        PowertrainType::Conv(c) => {
            body.line(2, "(\"driver\", Driver(())),");
            road(&mut body);
            conv_controller(&mut body, &mut cx, c)?;
            let alt = cx.positive(&["pt_type", "Conv", "alt_eff"], c.alt_eff, true)?;
            let aux = cx.positive(&["pwr_aux_base_watts"], v.pwr_aux_base_watts, false)? / alt;
            engine(&mut body, &mut cx, &c.fc, pt_key, aux, true)?;
            fuel_tank(&mut body, &cx, &c.fs, pt_key)?;
            wheels(
                &mut body,
                &cx,
                &v.chassis,
                mass,
                c.transmission.eff_interp,
                pt_key,
                false,
            )?;
            None
        }
        PowertrainType::Phev(_) | PowertrainType::FuelCell(_) => None,
    };
    body.line(1, "],");
    body.line(1, "couplings: [");
    for (a, b) in couplings(powertrain) {
        body.line(2, &format!("(\"{a}\", \"{b}\"),"));
    }
    body.line(1, "],");
    body.line(0, ")");

    let mut out = Text::default();
    header(&mut out, v, path, &name, powertrain, &cx.left_out);
    let ron = out.finish() + &body.finish();
    Ok(Imported {
        ron,
        name,
        fastsim_name: v.name.clone(),
        powertrain,
        initial_soc,
        left_out: cx.left_out,
    })
}

/// `2020 Chevrolet Bolt EV` → `fastsim_2020_chevrolet_bolt_ev`.
fn topology_name(fastsim: &str) -> String {
    let mut s = String::from("fastsim");
    let mut gap = true;
    for c in fastsim.chars() {
        if c.is_ascii_alphanumeric() {
            if gap {
                s.push('_');
            }
            s.push(c.to_ascii_lowercase());
            gap = false;
        } else {
            gap = true;
        }
    }
    s
}

fn describe(v: &Vehicle, pt: Powertrain) -> String {
    let mut parts = Vec::new();
    if let Some(y) = &v.year {
        match y {
            Year::Number(n) => parts.push(n.to_string()),
            Year::Text(t) if !t.is_empty() && !v.name.contains(t.as_str()) => parts.push(t.clone()),
            Year::Text(_) => {}
        }
    }
    for s in [&v.make, &v.model, &v.trim].into_iter().flatten() {
        if !v.name.contains(s.as_str()) {
            parts.push(s.clone());
        }
    }
    let extra = if parts.is_empty() {
        String::new()
    } else {
        format!(" ({})", parts.join(" "))
    };
    format!(
        "{}{extra}, {} imported from FASTSim 3.1",
        v.name,
        pt.fastsim_name()
    )
}

fn model_year(cx: &Ctx<'_>, v: &Vehicle) -> Result<Option<u32>, ImportError> {
    match &v.year {
        None => Ok(None),
        Some(Year::Number(n)) => Ok(Some(*n)),
        Some(Year::Text(t)) if t.trim().is_empty() => Ok(None),
        Some(Year::Text(t)) => {
            t.trim().parse().map(Some).map_err(|_| {
                cx.invalid(&["year"], format!("{t:?}"), "must be a year, e.g. \"2020\"")
            })
        }
    }
}

fn vehicle_mass(cx: &Ctx<'_>, v: &Vehicle) -> Result<f64, ImportError> {
    match v.mass_kilograms {
        Some(m) => cx.positive(&["mass_kilograms"], m, true),
        None => Err(cx.unsupported(
            &["mass_kilograms"],
            "a vehicle mass left to FASTSim to derive (~)",
            "give mass_kilograms: FASTSim writes the derived mass there after `Vehicle.init()` \
             (`Vehicle.from_file(f).to_yaml()`)",
        )),
    }
}

/// The thermal models evdevs does not have, listed for the header.
/// The first temperature \[K\] under `value` (keys `temperature_kelvin`, `temp_prev_kelvin`,
/// `te_set*_kelvin`) that is not FASTSim's default 22 °C, with its key.
fn off_default_temperature(value: &serde_norway::Value) -> Option<(String, f64)> {
    use serde_norway::Value;
    match value {
        Value::Mapping(m) => m.iter().find_map(|(k, v)| {
            let key = k.as_str().unwrap_or("");
            let is_temp = key == "temperature_kelvin"
                || key == "temp_prev_kelvin"
                || (key.starts_with("te_set") && key.ends_with("_kelvin"));
            match v.as_f64() {
                Some(t) if is_temp && (t - DEFAULT_TEMPERATURE_K).abs() > 1e-9 => {
                    Some((key.to_string(), t))
                }
                _ => off_default_temperature(v),
            }
        }),
        Value::Sequence(s) => s.iter().find_map(off_default_temperature),
        Value::Tagged(t) => off_default_temperature(&t.value),
        _ => None,
    }
}

/// A thermal model is left out only at FASTSim's default 22 °C, where it changes nothing.
fn check_at_default_temperature(
    cx: &Ctx<'_>,
    keys: &[&str],
    value: &serde_norway::Value,
) -> Result<(), ImportError> {
    match off_default_temperature(value) {
        Some((key, t)) => Err(cx.unsupported(
            keys,
            &format!(
                "a thermal model at {key} = {} K (not FASTSim's default 295.15 K)",
                num(t)
            ),
            "evdevs has no cabin, HVAC or battery thermal model; it matches FASTSim only at the \
             default 22 degC ambient, states and set points",
        )),
        None => Ok(()),
    }
}

fn thermal_notes(cx: &mut Ctx<'_>, v: &Vehicle, opts: &ImportOptions) -> Result<(), ImportError> {
    if let Some(Cabin::LumpedCabin(c)) = &v.cabin {
        check_at_default_temperature(cx, &["cabin"], c)?;
    }
    if let Some(Hvac::LumpedCabin(h) | Hvac::LumpedCabinAndRes(h)) = &v.hvac {
        check_at_default_temperature(cx, &["hvac"], h)?;
    }
    let res_thermal = match &v.pt_type {
        PowertrainType::Bev(b) => b.res.thrml.as_ref().map(|t| (t, "BEV")),
        PowertrainType::Hev(h) => h.res.thrml.as_ref().map(|t| (t, "HEV")),
        _ => None,
    };
    if let Some((ResThermal::Lumped(t), pt)) = res_thermal {
        check_at_default_temperature(cx, &["pt_type", pt, "res", "thrml"], t)?;
    }
    if let Some(Cabin::LumpedCabin(_)) = v.cabin {
        cx.note(
            "cabin thermal model (`cabin: LumpedCabin`): not modelled. At FASTSim's default 22 °C \
             ambient, cabin and set point, its HVAC draws 0 W, so the results agree there; in \
             other climates they do not.",
        );
    }
    match v.hvac {
        Some(Hvac::LumpedCabin(_)) | Some(Hvac::LumpedCabinAndRes(_)) => {
            cx.note("HVAC (`hvac`): not modelled; its aux draw is 0 W at FASTSim's default 22 °C.")
        }
        _ => {}
    }
    let (res, fc) = match &v.pt_type {
        PowertrainType::Bev(b) => (Some(&b.res), None),
        PowertrainType::Hev(h) => (Some(&h.res), Some(&h.fc)),
        PowertrainType::Conv(c) => (None, Some(&c.fc)),
        _ => (None, None),
    };
    if let Some(Some(ResThermal::Lumped(_))) = res.map(|r| &r.thrml) {
        cx.note(
            "battery thermal model (`res.thrml: RESLumpedThermal`): not modelled; the battery \
             stays at 22 °C, where its efficiency table is read.",
        );
    }
    if let Some(Some(FcThermal::Lumped(_))) = fc.map(|f| &f.thrml) {
        if !opts.drop_engine_thermal {
            let pt = match &v.pt_type {
                PowertrainType::Hev(_) => "HEV",
                _ => "Conv",
            };
            return Err(cx.unsupported(
                &["pt_type", pt, "fc", "thrml"],
                "the engine thermal model (FuelConverterThermal: a cold engine is less efficient \
                 and may be forced on)",
                "evdevs has no engine temperature, and a cold start changes FASTSim's fuel by tens \
                 of per cent; `--drop-engine-thermal` imports the engine as always warm (compare \
                 with FASTSim run with `fc.thrml: None`)",
            ));
        }
        cx.note(
            "engine thermal model (`fc.thrml: FuelConverterThermal`): not modelled; the engine \
             runs at its warm efficiency from the start (FASTSim lowers it while the engine is \
             cold), and a thermostat or warm-up forcing the engine on has no effect \
             (imported with --drop-engine-thermal).",
        );
    }
    Ok(())
}

fn header(out: &mut Text, v: &Vehicle, path: &Path, name: &str, pt: Powertrain, left: &[String]) {
    let file = path.file_name().map_or_else(
        || path.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    );
    out.comment(
        0,
        &format!(
            "{name}: {}, FASTSim `{}`, imported from `{file}` by `evdevs import fastsim`.",
            v.name,
            pt.fastsim_name()
        ),
    );
    out.blank_comment(0);
    out.comment(0, "FASTSim conventions kept here (docs/IMPORT.md):");
    let mut conventions = vec![
        "efficiency maps are 1-D functions of the output-power fraction P_out/P_max, with FASTSim's interpolation strategy and extrapolation rule;",
        "the vehicle mass is FASTSim's `mass_kilograms`, used for inertia, rolling and grade alike; g = 9.8 m/s2 and the air density is FASTSim's at 180 m and 22 degC;",
        "the traction limit is FASTSim's, a = mu g f_drive / (1 + s h mu / L), s = +1 for FWD and -1 for RWD (`drive_type`), h the magnitude of `cg_height_meters` (FASTSim writes a rear-driven car's negative);",
    ];
    match pt {
        Powertrain::Bev => conventions.extend([
            "FASTSim has no separate inverter (its motor map is battery terminal to shaft): the inverter is lossless;",
            "the motor regenerates at the map's zero-load efficiency (FASTSim clamps the lookup fraction at 0);",
            "the battery is an energy bucket with a one-way efficiency on the terminal power, starting at `max_soc` as FASTSim does;",
        ]),
        Powertrain::Hev => conventions.extend([
            "the HEV is a parallel hybrid through the wheels (FASTSim's HEV), with its RGWDB control as the GreedyBuffers strategy;",
            "the battery is an energy bucket starting mid-window; FASTSim repeats the cycle until charge-sustaining: run with `evdevs run --charge-sustaining`;",
            "engine fuel power = (P_shaft + P_aux)/eta((P_shaft + P_aux)/P_max); the aux load is drawn from the battery (AuxOnResPriority);",
        ]),
        Powertrain::Conv => conventions.extend([
            "the engine is always on (FASTSim `pt_cntrl: Normal`) and carries the aux load through the alternator (`pwr_aux_base_watts / alt_eff`);",
        ]),
    }
    conventions.push("fuel is simulated as energy and reported in litres at 33.7 kWh per US gallon (the FuelTank default).");
    for c in conventions {
        if pt == Powertrain::Bev && c.starts_with("fuel") {
            continue;
        }
        out.comment(0, &format!(" * {c}"));
    }
    if !left.is_empty() {
        out.blank_comment(0);
        out.comment(
            0,
            "Not expressed in evdevs (FASTSim models these; this file leaves them out):",
        );
        for l in left {
            out.comment(0, &format!(" * {l}"));
        }
    }
}

fn road(body: &mut Text) {
    body.comment(
        2,
        "Grade from the drive cycle's optional `grade` column (0 for udds/hwfet).",
    );
    body.line(2, "(\"road\", Road((profile: FromCycle))),");
}

fn inverter(body: &mut Text) {
    body.comment(
        2,
        "FASTSim has no separate inverter (its motor map is battery terminal to shaft): lossless.",
    );
    body.line(2, "(\"inverter\", Inverter((efficiency: 1.0))),");
}

/// The couplings of the bundled model of the same powertrain.
fn couplings(pt: Powertrain) -> Vec<(&'static str, &'static str)> {
    let mut c = vec![
        ("driver.demand_w", "controller.demand_w"),
        ("wheels.speed_mps", "driver.speed_mps"),
        ("wheels.speed_mps", "controller.speed_mps"),
        ("road.grade", "wheels.grade"),
        ("road.grade", "driver.grade"),
        ("road.alarm_m", "wheels.alarm_m"),
        ("wheels.position_m", "road.position_m"),
    ];
    let electric = [
        ("controller.motor_w", "motor.request_w"),
        ("motor.shaft_w", "wheels.motor_w"),
        ("controller.brake_w", "wheels.brake_w"),
        ("motor.elec_w", "inverter.ac_w"),
        ("inverter.dc_w", "battery.load_w"),
        ("battery.soc", "controller.soc"),
        ("battery.max_discharge_w", "controller.max_discharge_w"),
        ("battery.max_charge_w", "controller.max_charge_w"),
    ];
    let engine = [
        ("controller.engine_w", "engine.request_w"),
        ("controller.engine_on", "engine.on"),
        ("engine.shaft_w", "wheels.engine_w"),
        ("engine.fuel_w", "fuel_tank.fuel_w"),
        ("fuel_tank.empty", "controller.inhibit"),
    ];
    match pt {
        Powertrain::Bev => c.extend(electric),
        Powertrain::Hev => {
            c.extend(electric);
            c.extend(engine);
        }
        Powertrain::Conv => {
            c.extend(engine[..3].iter().copied());
            c.push(("controller.brake_w", "wheels.brake_w"));
            c.extend(engine[3..].iter().copied());
        }
    }
    c
}
