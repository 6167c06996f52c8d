//! The components: machine maps, battery, chassis and wheels, engine and fuel tank.

use super::*;

/// `Map(x: …, eff: …, strategy: …, extrapolate: …)` from a FASTSim 1-D interpolator over the
/// output-power fraction.
pub(super) fn efficiency_map(
    cx: &Ctx<'_>,
    keys: &[&str],
    m: &Interp1,
) -> Result<String, ImportError> {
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

pub(super) fn strategy_comment(m: &Interp1) -> &'static str {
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

pub(super) fn motor(body: &mut Text, cx: &Ctx<'_>, em: &Em, pt: &str) -> Result<(), ImportError> {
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

pub(super) fn battery(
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
pub(super) fn c_rate_table(
    cx: &Ctx<'_>,
    keys: &[&str],
    t: &Interp2,
) -> Result<String, ImportError> {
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
pub(super) fn wheels(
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
             Driver's control period) and RK4 steps of at most 1 s (h_max_s).",
        );
        body.line(3, "sample_period_s: 1.0,");
        body.line(3, "method: Rk4,");
    } else {
        body.comment(3, "Numerics as models/hev_prius.ron and conv_fusion.ron.");
        body.line(3, "method: Rk45(rtol: 1e-9, atol: 1e-9),");
    }
    body.line(3, "h_max_s: 1.0,");
    body.line(2, "))),");
    Ok(())
}

pub(super) fn engine(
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

pub(super) fn fuel_tank(
    body: &mut Text,
    cx: &Ctx<'_>,
    fs: &Fs,
    pt: &str,
) -> Result<(), ImportError> {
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
