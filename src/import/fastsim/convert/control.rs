//! The controllers: FASTSim's HEV RGWDB as GreedyBuffers, its Conv controls as
//! Conventional or ConventionalStartStop.

use super::super::FASTSIM_RES_PER_FUEL_LIM;
use super::*;

pub(super) fn hev_controller(
    body: &mut Text,
    cx: &mut Ctx<'_>,
    h: &super::super::schema::Hev,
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
            if (lim - FASTSIM_RES_PER_FUEL_LIM).abs() > 1e-12 {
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
    for (field, speed, coeff, from) in [
        (
            "soc_disch_buffer",
            disch_speed,
            disch_coeff,
            "speed_soc_disch_buffer_*",
        ),
        (
            "soc_regen_buffer",
            regen_speed,
            regen_coeff,
            "speed_soc_regen_buffer_*",
        ),
    ] {
        let code = format!(
            "{field}: Some((speed_mps: {}, coeff: {})),",
            num(speed),
            num(coeff)
        );
        body.comment_line(4, &code, from);
    }
    body.line(3, "),");
    body.line(2, "))),");
    Ok(())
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
pub(super) fn conv_controller(
    body: &mut Text,
    cx: &mut Ctx<'_>,
    c: &super::super::schema::Conv,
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
