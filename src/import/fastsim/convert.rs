//! FASTSim's vehicle, field by field, into an evdevs topology: the blocks of
//! `models/bev_bolt.ron` (BEV), `models/hev_prius.ron` (HEV) and `models/conv_fusion.ron`
//! (Conv), with the same conventions and numerics, so that importing those three vehicles
//! gives the bundled models' results.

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

/// `Map(x: …, eff: …, strategy: …, extrapolate: …)` from a FASTSim 1-D interpolator over the
/// output-power fraction.
fn efficiency_map(cx: &Ctx<'_>, keys: &[&str], m: &Interp1) -> Result<String, ImportError> {
    let grid = match m.data.grid.as_slice() {
        [g] => g,
        _ => {
            return Err(cx.invalid(
                keys,
                format!("a grid of {} axes", m.data.grid.len()),
                "a 1-D map has one grid axis",
            ))
        }
    };
    // FASTSim's rule for these maps: the grid spans [0, 1] (or [-1, 1], a regen half, which
    // evdevs's machines do not take: they regenerate at the zero-load efficiency).
    let (first, last) = (grid.first().copied(), grid.last().copied());
    if first == Some(-1.0) && last == Some(1.0) {
        return Err(cx.unsupported(
            keys,
            "a map over [-1, 1] (its negative half is the regeneration efficiency)",
            "evdevs's machines regenerate at one efficiency (`regen_efficiency`); give the map \
             over [0, 1]",
        ));
    }
    if first != Some(0.0) || last != Some(1.0) {
        let mut k = keys.to_vec();
        k.extend(["data", "grid"]);
        return Err(cx.invalid(
            &k,
            format!(
                "[{} .. {}]",
                first.map_or("?".into(), num),
                last.map_or("?".into(), num)
            ),
            "must range over [0, 1] (output-power fraction), as FASTSim requires",
        ));
    }
    if let Some(i) = m.data.values.iter().position(|&e| e == 0.0) {
        let mut k = keys.to_vec();
        k.extend(["data", "values"]);
        return Err(cx.unsupported(
            &k,
            &format!(
                "an efficiency of 0 (values[{i}], at output fraction {})",
                grid.get(i).map_or("?".into(), |x| num(*x))
            ),
            "evdevs's efficiency maps are in (0, 1] (FASTSim's 0 at zero output sets the \
             efficiency near idle, interpolated towards it); write a non-zero value, knowing \
             that the idle fuel will then differ from FASTSim's",
        ));
    }
    let strategy = match m.strategy {
        Strategy1::Linear => None,
        Strategy1::LeftNearest | Strategy1::Step(StepSide::Lower) => Some("LeftNearest"),
        Strategy1::RightNearest | Strategy1::Step(StepSide::Upper) => Some("RightNearest"),
        Strategy1::Nearest | Strategy1::Step(StepSide::Nearest) => Some("Nearest"),
    };
    let extrapolate = match m.extrapolate {
        Extrapolate::Clamp => None,
        Extrapolate::Error => Some("Error"),
        other => {
            let mut k = keys.to_vec();
            k.push("extrapolate");
            return Err(cx.unsupported(
                &k,
                &format!("extrapolate: {other:?}"),
                "evdevs maps clamp or require their grid to cover [0, 1] (Clamp or Error)",
            ));
        }
    };
    let mut s = format!("Map(x: {}, eff: {}", list(grid), list(&m.data.values));
    if let Some(st) = strategy {
        s.push_str(&format!(", strategy: {st}"));
    }
    if let Some(e) = extrapolate {
        s.push_str(&format!(", extrapolate: {e}"));
    }
    s.push(')');
    Ok(s)
}

fn strategy_comment(m: &Interp1) -> &'static str {
    match m.strategy {
        Strategy1::Step(StepSide::Lower) | Strategy1::LeftNearest => {
            " FASTSim `Step: Lower` = LeftNearest: a step function, the value at the grid point at or below x."
        }
        Strategy1::Step(StepSide::Upper) | Strategy1::RightNearest => {
            " FASTSim `Step: Upper` = RightNearest: the value at the grid point at or above x."
        }
        Strategy1::Nearest | Strategy1::Step(StepSide::Nearest) => {
            " FASTSim `Nearest`: the value at the nearest grid point."
        }
        _ => " Linear between grid points (FASTSim `Linear`).",
    }
}

fn motor(body: &mut Text, cx: &Ctx<'_>, em: &Em, pt: &str) -> Result<(), ImportError> {
    let p = cx.positive(
        &["pt_type", pt, "em", "pwr_out_max_watts"],
        em.pwr_out_max_watts,
        true,
    )?;
    let map = efficiency_map(
        cx,
        &["pt_type", pt, "em", "eff_interp_achieved"],
        &em.eff_interp_achieved,
    )?;
    body.comment(
        2,
        &format!(
            "Motor: em.pwr_out_max_watts; efficiency over P_mech/P_max from em.eff_interp_achieved.{} \
             regen_efficiency: default = the map at zero load (FASTSim 3.1 clamps the fraction at 0).",
            strategy_comment(&em.eff_interp_achieved)
        ),
    );
    body.line(2, "(\"motor\", Motor((");
    body.comment_line(
        3,
        &format!("max_power_w: {},", num(p)),
        "em.pwr_out_max_watts",
    );
    body.comment_line(3, &format!("efficiency: {map},"), "em.eff_interp_achieved");
    body.line(2, "))),");
    Ok(())
}

fn battery(
    body: &mut Text,
    cx: &Ctx<'_>,
    res: &Res,
    pt: &str,
    initial_soc: f64,
    aux_w: f64,
    bev: bool,
) -> Result<(), ImportError> {
    let k = |f: &'static str| ["pt_type", pt, "res", f];
    let energy = cx.positive(
        &k("energy_capacity_joules"),
        res.energy_capacity_joules,
        true,
    )?;
    let p_max = cx.positive(&k("pwr_out_max_watts"), res.pwr_out_max_watts, true)?;
    let aux = cx.positive(&["pwr_aux_base_watts"], aux_w, false)?;
    for (f, x) in [("min_soc", res.min_soc), ("max_soc", res.max_soc)] {
        if !(0.0..=1.0).contains(&x) {
            return Err(cx.invalid(&k(f), x, "must be in [0, 1]"));
        }
    }
    if res.min_soc >= res.max_soc {
        return Err(cx.invalid(&k("min_soc"), res.min_soc, "must be below max_soc"));
    }
    body.line(2, "(\"battery\", Battery((");
    body.line(3, "battery: (");
    body.comment_line(
        4,
        &format!("capacity: EnergyWh({}),", num(energy / 3600.0)),
        &format!("res.energy_capacity_joules {} J / 3600", num(energy)),
    );
    body.comment_line(
        4,
        "r0_ohm: 0.0,",
        "energy bucket: no OCV, no resistance (FASTSim's RES)",
    );
    match &res.eff_interp {
        ResEff::Constant(e) => {
            body.comment_line(
                4,
                &format!("efficiency: Constant({}),", num(*e)),
                "res.eff_interp Constant, one-way",
            );
        }
        ResEff::CRateTemperature(t) => {
            let keys = k("eff_interp");
            let table = c_rate_table(cx, &keys, t)?;
            body.comment(
                4,
                "One-way efficiency over C-rate = P_terminal[W]/capacity[Wh] (negative = charging) x \
                 temperature [degC], FASTSim's CRateTemperature table (res.eff_interp), read at 22 \
                 degC (no battery thermal model here).",
            );
            body.line(4, &format!("efficiency: CRateTemperature({table}),"));
        }
        ResEff::CRate(_) => {
            return Err(cx.unsupported(
                &k("eff_interp"),
                "a CRate-only efficiency table",
                "write it as CRateTemperature with one temperature repeated, or as Constant",
            ))
        }
    }
    body.comment_line(4, &format!("soc_min: {},", num(res.min_soc)), "res.min_soc");
    body.comment_line(4, &format!("soc_max: {},", num(res.max_soc)), "res.max_soc");
    body.comment(
        4,
        "FASTSim: the same |P_terminal| <= res.pwr_out_max_watts both ways.",
    );
    body.line(4, &format!("max_discharge_power_w: Some({}),", num(p_max)));
    body.line(4, &format!("max_charge_power_w: Some({}),", num(p_max)));
    body.line(3, "),");
    let soc_note = if bev {
        "FASTSim starts a BEV at res.max_soc"
    } else {
        "FASTSim starts an HEV at (min_soc + max_soc)/2"
    };
    body.comment_line(3, &format!("initial_soc: {},", num(initial_soc)), soc_note);
    body.comment_line(
        3,
        &format!("aux_w: {},", num(aux)),
        "pwr_aux_base_watts, drawn from the battery terminal",
    );
    if bev {
        body.comment(
            3,
            "Numerics as models/bev_bolt.ron: the bucket's derivative is constant between inputs, \
             so one Euler step per 1 s sample is exact.",
        );
        body.line(3, "method: Euler,");
        body.line(3, "h_max_s: 1.0,");
        body.line(3, "sample_period_s: 1.0,");
    }
    body.line(2, "))),");
    Ok(())
}

/// `(x: C-rates, y: temperatures, values: rows)` of FASTSim's `CRateTemperature`.
fn c_rate_table(cx: &Ctx<'_>, keys: &[&str], t: &Interp2) -> Result<String, ImportError> {
    let (x, y) = match t.data.grid.as_slice() {
        [x, y] => (x, y),
        _ => {
            return Err(cx.invalid(
                keys,
                format!("a grid of {} axes", t.data.grid.len()),
                "CRateTemperature has two grid axes (C-rate, temperature)",
            ))
        }
    };
    if t.strategy == Strategy2::Nearest {
        return Err(cx.unsupported(
            keys,
            "a Nearest 2-D battery table",
            "evdevs interpolates 2-D tables bilinearly (Linear)",
        ));
    }
    match t.extrapolate {
        Extrapolate::Clamp => {}
        // FASTSim fails a run that reads outside the grid; the temperature it reads is 22 °C.
        Extrapolate::Error
            if y.first().is_some_and(|&lo| lo > BATTERY_TEMPERATURE_C)
                || y.last().is_some_and(|&hi| hi < BATTERY_TEMPERATURE_C) =>
        {
            let mut k = keys.to_vec();
            k.push("extrapolate");
            return Err(cx.unsupported(
                &k,
                "extrapolate: Error on a temperature grid without 22 °C",
                "FASTSim reads the table at 22 °C and fails outside it; extend the grid or use Clamp",
            ));
        }
        Extrapolate::Error => {}
        other => {
            return Err(cx.unsupported(
                keys,
                &format!("extrapolate: {other:?}"),
                "evdevs clamps 2-D tables outside their grid (Clamp)",
            ))
        }
    }
    let rows: Vec<String> = t.data.values.iter().map(|r| list(r)).collect();
    Ok(format!(
        "(x: {}, y: {}, values: [{}])",
        list(x),
        list(y),
        rows.join(", ")
    ))
}

#[allow(clippy::too_many_arguments)]
fn wheels(
    body: &mut Text,
    cx: &Ctx<'_>,
    c: &Chassis,
    mass: f64,
    driveline_eff: f64,
    pt: &str,
    bev: bool,
) -> Result<(), ImportError> {
    let k = |f: &'static str| ["chassis", f];
    let radius = match c.wheel_radius_meters {
        Some(r) => cx.positive(&k("wheel_radius_meters"), r, true)?,
        None => {
            return Err(cx.unsupported(
                &k("wheel_radius_meters"),
                "a wheel radius left to FASTSim to derive from `tire_code`",
                "give wheel_radius_meters",
            ))
        }
    };
    let inertia = cx.positive(
        &k("wheel_inertia_kilogram_square_meters"),
        c.wheel_inertia_kilogram_square_meters,
        false,
    )?;
    let eff = driveline_eff;
    if !(eff > 0.0 && eff <= 1.0) {
        return Err(cx.invalid(
            &["pt_type", pt, "transmission", "eff_interp"],
            eff,
            "must be in (0, 1]",
        ));
    }
    let cg = c.cg_height_meters;
    if !cg.is_finite() {
        return Err(cx.invalid(&k("cg_height_meters"), cg, "must be finite"));
    }
    // FASTSim 3.1's traction limit follows `drive_type`, with the height's magnitude (its RWD
    // files write the height negative; the sign does not enter the limit).
    let drive = match c.drive_type {
        DriveType::Fwd => "FWD",
        DriveType::Rwd => "RWD",
        DriveType::Awd | DriveType::FourWd => {
            return Err(cx.unsupported(
                &k("drive_type"),
                "an all-wheel-drive traction limit",
                "evdevs's AWD splits the force between the axles (models/bev_awd.ron), which \
                 FASTSim's single-axle formula does not; import with drive_type FWD or RWD",
            ))
        }
    };
    let drive_note = if cg < 0.0 {
        format!("chassis.drive_type {drive}; FASTSim's negative height of a rear-driven car is its magnitude")
    } else {
        format!("chassis.drive_type {drive}")
    };
    body.line(2, "(\"wheels\", Wheels((");
    body.line(3, "road_load: (");
    body.comment_line(
        4,
        &format!("mass_kg: {},", num(mass)),
        "mass_kilograms (FASTSim's whole-vehicle mass)",
    );
    let m_rot = inertia * f64::from(c.num_wheels) / (radius * radius);
    body.comment_line(
        4,
        &format!(
            "rotating_mass: Wheels(inertia_kg_m2: {}, count: {}, radius_m: {}),",
            num(inertia),
            c.num_wheels,
            num(radius)
        ),
        &format!("chassis.wheel_*: {m_rot:.2} kg equivalent"),
    );
    body.comment_line(
        4,
        &format!("drag_coef: {},", num(c.drag_coef)),
        "chassis.drag_coef",
    );
    body.comment_line(
        4,
        &format!("frontal_area_m2: {},", num(c.frontal_area_square_meters)),
        "chassis.frontal_area_square_meters",
    );
    body.comment_line(
        4,
        &format!("air_density_kg_m3: {},", num(AIR_DENSITY_KG_M3)),
        "FASTSim Air::get_density at 180 m, 22 degC",
    );
    body.comment_line(
        4,
        &format!("rolling_coef: {},", num(c.wheel_rr_coef)),
        "chassis.wheel_rr_coef",
    );
    body.comment_line(4, &format!("g_mps2: {},", num(G_MPS2)), "FASTSim's g");
    body.line(4, "traction: Some((");
    body.comment_line(
        5,
        &format!("friction_coef: {},", num(c.wheel_fric_coef)),
        "chassis.wheel_fric_coef",
    );
    body.comment_line(
        5,
        &format!("drive_axle_weight_frac: {},", num(c.drive_axle_weight_frac)),
        "chassis.drive_axle_weight_frac",
    );
    body.comment_line(
        5,
        &format!("cg_height_m: {},", num(cg.abs())),
        "|chassis.cg_height_meters|",
    );
    body.comment_line(
        5,
        &format!("wheelbase_m: {},", num(c.wheel_base_meters)),
        "chassis.wheel_base_meters",
    );
    body.comment_line(5, &format!("drive: {drive},"), &drive_note);
    body.line(4, ")),");
    body.line(3, "),");
    body.comment_line(
        3,
        &format!("driveline_eff: {},", num(eff)),
        "transmission.eff_interp",
    );
    if bev {
        body.comment(
            3,
            "Numerics as models/bev_bolt.ron: speed samples every 1 s (FASTSim's time step, the \
             Driver's control period) and adaptive Dormand-Prince steps.",
        );
        body.line(3, "sample_period_s: 1.0,");
        body.line(3, "method: Rk45(rtol: 1e-6, atol: 1e-6),");
    } else {
        body.comment(3, "Numerics as models/hev_prius.ron and conv_fusion.ron.");
        body.line(3, "method: Rk45(rtol: 1e-9, atol: 1e-9),");
    }
    body.line(3, "h_max_s: 1.0,");
    body.line(2, "))),");
    Ok(())
}

fn engine(
    body: &mut Text,
    cx: &mut Ctx<'_>,
    fc: &Fc,
    pt: &str,
    aux_w: f64,
    on_at_start: bool,
) -> Result<(), ImportError> {
    let k = |f: &'static str| ["pt_type", pt, "fc", f];
    let p = cx.positive(&k("pwr_out_max_watts"), fc.pwr_out_max_watts, true)?;
    let idle = cx.positive(&k("pwr_idle_fuel_watts"), fc.pwr_idle_fuel_watts, false)?;
    cx.positive(
        &k("pwr_out_max_init_watts"),
        fc.pwr_out_max_init_watts,
        false,
    )?;
    cx.positive(&k("pwr_ramp_lag_seconds"), fc.pwr_ramp_lag_seconds, false)?;
    let map = efficiency_map(
        cx,
        &k("eff_interp_from_pwr_out"),
        &fc.eff_interp_from_pwr_out,
    )?;
    cx.note(format!(
        "the engine's transient power ramp (fc.pwr_out_max_init_watts {} W rising to the maximum \
         over fc.pwr_ramp_lag_seconds {} s): not used, as in the bundled models (docs/MODELS.md, \
         Engine); it binds only on launches harder than UDDS and HWFET's.",
        num(fc.pwr_out_max_init_watts),
        num(fc.pwr_ramp_lag_seconds)
    ));
    body.comment(
        2,
        &format!(
            "Engine: fuel power = (P_shaft + P_aux)/eta((P_shaft + P_aux)/P_max), \
             fc.eff_interp_from_pwr_out.{}",
            strategy_comment(&fc.eff_interp_from_pwr_out)
        ),
    );
    body.line(2, "(\"engine\", Engine((");
    body.comment_line(
        3,
        &format!("max_power_w: {},", num(p)),
        "fc.pwr_out_max_watts",
    );
    body.comment_line(
        3,
        &format!("efficiency: {map},"),
        "fc.eff_interp_from_pwr_out",
    );
    body.comment_line(
        3,
        &format!("idle_fuel_w: {},", num(idle)),
        "fc.pwr_idle_fuel_watts",
    );
    let aux_note = if on_at_start {
        "pwr_aux_base_watts / alt_eff"
    } else {
        "the aux load comes from the battery"
    };
    body.comment_line(3, &format!("aux_w: {},", num(aux_w)), aux_note);
    body.line(3, &format!("on_at_start: {on_at_start},"));
    body.line(2, "))),");
    Ok(())
}

fn fuel_tank(body: &mut Text, cx: &Ctx<'_>, fs: &Fs, pt: &str) -> Result<(), ImportError> {
    let k = |f: &'static str| ["pt_type", pt, "fs", f];
    let energy = cx.positive(
        &k("energy_capacity_joules"),
        fs.energy_capacity_joules,
        true,
    )?;
    cx.positive(&k("pwr_out_max_watts"), fs.pwr_out_max_watts, true)?;
    let (lhv, lhv_note) = match fs.specific_energy_joules_per_kilogram {
        Some(e) => (cx.positive(&k("specific_energy_joules_per_kilogram"), e, true)?, "fs.specific_energy_joules_per_kilogram"),
        None => (GASOLINE_LHV_J_PER_KG, "FASTSim's gasoline value (fs.specific_energy_joules_per_kilogram: ~); it only converts energy to mass"),
    };
    body.line(2, "(\"fuel_tank\", FuelTank((");
    body.comment_line(3, &format!("fuel_lhv_j_per_kg: {},", num(lhv)), lhv_note);
    body.comment_line(
        3,
        &format!("initial_fuel_kg: Some({}),", num(energy / lhv)),
        &format!("fs.energy_capacity_joules {} J / LHV", num(energy)),
    );
    body.comment(
        3,
        "fuel_energy_density_j_per_l: default, FASTSim's 33.7 kWh per US gallon.",
    );
    body.line(2, "))),");
    Ok(())
}

fn hev_controller(
    body: &mut Text,
    cx: &mut Ctx<'_>,
    h: &super::schema::Hev,
) -> Result<(), ImportError> {
    let r: &Rgwdb = match &h.pt_cntrl {
        HevControl::Rgwdb(r) => r,
        HevControl::Placeholder => {
            return Err(cx.unsupported(
                &["pt_type", "HEV", "pt_cntrl"],
                "Placeholder (no HEV controller)",
                "give RGWDB, FASTSim's HEV controller",
            ))
        }
    };
    if let Some(sp) = &h.sim_params {
        let sk = |f: &'static str| ["pt_type", "HEV", "sim_params", f];
        if sp.balance_soc == Some(false) {
            return Err(cx.unsupported(
                &sk("balance_soc"),
                "balance_soc: false (one run from the initial SOC)",
                "evdevs's charge-sustaining run (`--charge-sustaining`) balances the SOC as \
                 FASTSim's default does; a single run is `evdevs run` without it, from the \
                 topology's initial_soc",
            ));
        }
        if let Some(lim) = sp.res_per_fuel_lim {
            if (lim - evdevs_soc_balance_tol()).abs() > 1e-12 {
                return Err(cx.unsupported(
                    &sk("res_per_fuel_lim"),
                    &format!(
                        "res_per_fuel_lim: {} (not FASTSim's default 0.005)",
                        num(lim)
                    ),
                    "evdevs's charge-sustaining criterion is FASTSim's default, |net battery \
                     energy| < 0.5 % of fuel energy",
                ));
            }
        }
    }
    let k = |f: &'static str| ["pt_type", "HEV", "pt_cntrl", "RGWDB", f];
    let frac_on = cx.given(
        &k("frac_pwr_demand_fc_forced_on"),
        r.frac_pwr_demand_fc_forced_on,
    )?;
    let frac_eff = cx.given(
        &k("frac_of_most_eff_pwr_to_run_fc"),
        r.frac_of_most_eff_pwr_to_run_fc,
    )?;
    let min_on = cx.given(&k("fc_min_time_on_seconds"), r.fc_min_time_on_seconds)?;
    let forced_on = cx.given(
        &k("speed_fc_forced_on_meters_per_second"),
        r.speed_fc_forced_on_meters_per_second,
    )?;
    let buf_speed = cx.given(
        &k("speed_soc_fc_on_buffer_meters_per_second"),
        r.speed_soc_fc_on_buffer_meters_per_second,
    )?;
    let buf_coeff = cx.given(
        &k("speed_soc_fc_on_buffer_coeff"),
        r.speed_soc_fc_on_buffer_coeff,
    )?;
    let disch_speed = cx.given(
        &k("speed_soc_disch_buffer_meters_per_second"),
        r.speed_soc_disch_buffer_meters_per_second,
    )?;
    let disch_coeff = cx.given(
        &k("speed_soc_disch_buffer_coeff"),
        r.speed_soc_disch_buffer_coeff,
    )?;
    let regen_speed = cx.given(
        &k("speed_soc_regen_buffer_meters_per_second"),
        r.speed_soc_regen_buffer_meters_per_second,
    )?;
    let regen_coeff = cx.given(
        &k("speed_soc_regen_buffer_coeff"),
        r.speed_soc_regen_buffer_coeff,
    )?;
    if r.temp_fc_forced_on_kelvin.is_some() || r.temp_fc_allowed_off_kelvin.is_some() {
        cx.note(
            "RGWDB's engine temperature thresholds (temp_fc_forced_on_kelvin, \
             temp_fc_allowed_off_kelvin): not modelled (no engine temperature).",
        );
    }
    let fc_max = h.fc.pwr_out_max_watts;
    let em_max = h.em.pwr_out_max_watts;
    let on_w = frac_on * (em_max + h.fc.pwr_out_max_init_watts);
    let (x_peak, _) = peak(&h.fc.eff_interp_from_pwr_out);
    let run_w = frac_eff * x_peak * fc_max;
    body.comment(2, "FASTSim's HEV controller RGWDB (RESGreedyWithDynamicBuffers), as GreedyBuffers: the battery first, the engine when on at its most efficient power.");
    body.line(2, "(\"controller\", Controller((");
    body.line(3, "strategy: GreedyBuffers(");
    body.comment(
        4,
        &format!(
            "frac_pwr_demand_fc_forced_on ({}) x (em.pwr_out_max_watts {} + fc.pwr_out_max_init_watts {}).",
            num(frac_on),
            num(em_max),
            num(h.fc.pwr_out_max_init_watts)
        ),
    );
    body.line(4, &format!("engine_on_power_w: {},", num(on_w)));
    body.comment(
        4,
        &format!(
            "frac_of_most_eff_pwr_to_run_fc ({}) x the power of peak efficiency ({} x fc.pwr_out_max_watts {}).",
            num(frac_eff),
            num(x_peak),
            num(fc_max)
        ),
    );
    body.line(4, &format!("engine_power_w: {},", num(run_w)));
    body.comment_line(
        4,
        &format!("engine_min_on_s: {},", num(min_on)),
        "fc_min_time_on_seconds",
    );
    body.comment_line(
        4,
        &format!("engine_forced_on_speed_mps: Some({}),", num(forced_on)),
        "speed_fc_forced_on_meters_per_second",
    );
    body.comment_line(
        4,
        &format!("soc_fc_on_buffer_speed_mps: {},", num(buf_speed)),
        "speed_soc_fc_on_buffer_meters_per_second",
    );
    body.comment_line(
        4,
        &format!("soc_fc_on_buffer_coeff: {},", num(buf_coeff)),
        "speed_soc_fc_on_buffer_coeff",
    );
    body.comment(
        4,
        "The discharge and regen buffers derate the battery's limits near its SOC bounds \
         (FASTSim's set_pwr_disch_max / set_pwr_charge_max).",
    );
    body.comment_line(
        4,
        &format!(
            "soc_disch_buffer: Some((speed_mps: {}, coeff: {})),",
            num(disch_speed),
            num(disch_coeff)
        ),
        "speed_soc_disch_buffer_*",
    );
    body.comment_line(
        4,
        &format!(
            "soc_regen_buffer: Some((speed_mps: {}, coeff: {})),",
            num(regen_speed),
            num(regen_coeff)
        ),
        "speed_soc_regen_buffer_*",
    );
    body.line(3, "),");
    body.line(2, "))),");
    Ok(())
}

/// The charge-sustaining tolerance of `evdevs run --charge-sustaining` (FASTSim's default
/// `res_per_fuel_lim`).
fn evdevs_soc_balance_tol() -> f64 {
    0.005
}

/// The first grid point of highest efficiency, and that efficiency (FASTSim's
/// `pwr_for_peak_eff` is the first maximum).
fn peak(m: &Interp1) -> (f64, f64) {
    let grid = m.data.grid.first().map_or(&[][..], |g| g.as_slice());
    let mut best = (0.0, f64::NEG_INFINITY);
    for (x, e) in grid.iter().zip(&m.data.values) {
        if *e > best.1 {
            best = (*x, *e);
        }
    }
    best
}

/// FASTSim's Conv controls: `Normal` is [`Strategy::Conventional`]; start-stop and fuel
/// cut-off make it `ConventionalStartStop`.
fn conv_controller(
    body: &mut Text,
    cx: &mut Ctx<'_>,
    c: &super::schema::Conv,
) -> Result<(), ImportError> {
    let k = |f: &'static str| ["pt_type", "Conv", "pt_cntrl", "StartStop", f];
    let start_stop = match &c.pt_cntrl {
        Some(ConvControl::StartStop(ss)) => {
            let min_on = ss.fc_min_time_on_seconds.unwrap_or(5.0);
            let delay = ss
                .time_delay_after_stop_until_fc_can_turn_off_seconds
                .unwrap_or(1.0);
            let stopped = ss.stopped_speed_threshold_meters_per_second.unwrap_or(0.05);
            cx.positive(&k("fc_min_time_on_seconds"), min_on, false)?;
            cx.positive(
                &k("time_delay_after_stop_until_fc_can_turn_off_seconds"),
                delay,
                false,
            )?;
            cx.positive(
                &k("stopped_speed_threshold_meters_per_second"),
                stopped,
                false,
            )?;
            if ss.temp_fc_forced_on_kelvin.is_some() || ss.temp_fc_allowed_off_kelvin.is_some() {
                cx.note(
                    "StartStop's engine temperature thresholds (temp_fc_forced_on_kelvin, \
                     temp_fc_allowed_off_kelvin): not modelled (no engine temperature).",
                );
            }
            Some((min_on, delay, stopped))
        }
        Some(ConvControl::Normal) | None => None,
    };
    let dfco = match &c.dfco_cntrl {
        Some(d) if d.dfco_enabled => {
            let dk = |f: &'static str| ["pt_type", "Conv", "dfco_cntrl", f];
            let v = cx.positive(
                &dk("minimum_dfco_speed_meters_per_second"),
                d.minimum_dfco_speed_meters_per_second,
                false,
            )?;
            let a = d.minimum_dfco_deceleration_meters_per_second_squared;
            if !(a.is_finite() && a <= 0.0) {
                return Err(cx.invalid(
                    &dk("minimum_dfco_deceleration_meters_per_second_squared"),
                    a,
                    "must be finite and ≤ 0 (as FASTSim requires)",
                ));
            }
            Some((v, a))
        }
        _ => None,
    };
    if start_stop.is_none() && dfco.is_none() {
        body.comment(2, "FASTSim `pt_cntrl: Normal`: the engine always on.");
        body.line(2, "(\"controller\", Controller((strategy: Conventional))),");
        return Ok(());
    }
    body.comment(
        2,
        "FASTSim's Conv controls with start-stop and/or deceleration fuel cut-off.",
    );
    body.line(2, "(\"controller\", Controller((");
    body.line(3, "strategy: ConventionalStartStop(");
    if let Some((min_on, delay, stopped)) = start_stop {
        body.comment(4, "pt_cntrl.StartStop: fc_min_time_on_seconds, time_delay_after_stop_until_fc_can_turn_off_seconds, stopped_speed_threshold_meters_per_second.");
        body.line(
            4,
            &format!(
                "start_stop: Some((engine_min_on_s: {}, stop_delay_s: {}, stopped_speed_mps: {})),",
                num(min_on),
                num(delay),
                num(stopped)
            ),
        );
    }
    if let Some((v, a)) = dfco {
        body.comment(4, "dfco_cntrl: minimum_dfco_speed_meters_per_second, minimum_dfco_deceleration_meters_per_second_squared (FASTSim's on the trace, here the vehicle's).");
        body.line(
            4,
            &format!(
                "fuel_cut_off: Some((min_speed_mps: {}, max_accel_mps2: {})),",
                num(v),
                num(a)
            ),
        );
    }
    body.line(3, "),");
    body.line(2, "))),");
    Ok(())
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
