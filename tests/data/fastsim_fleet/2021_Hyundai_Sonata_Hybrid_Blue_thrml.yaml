---
name: 2021 Hyundai Sonata Hybrid Blue
min_fastsim_version: 3.1.0
doc: ~
year: "2021"
make: ~
model: ~
trim: ~
pt_type:
  HEV:
    res:
      thrml:
        RESLumpedThermal:
          heat_capacitance_joules_per_kelvin: 200000.0
          conductance_to_amb_watts_per_kelvin: 0.1
          conductance_to_cab_watts_per_kelvin: 0.5
          state:
            i: 0
            temperature_kelvin: 295.15
            temp_prev_kelvin: 295.15
            pwr_thrml_from_cabin_watts: 0.0
            energy_thrml_from_cabin_joules: 0.0
            pwr_thrml_from_amb_watts: 0.0
            energy_thrml_from_amb_joules: 0.0
            pwr_thrml_hvac_to_res_watts: 0.0
            energy_thrml_hvac_to_res_joules: 0.0
            pwr_thrml_loss_watts: 0.0
            energy_thrml_loss_joules: 0.0
          save_interval: ~
      mass_kilograms: ~
      specific_energy_joules_per_kilogram: ~
      pwr_out_max_watts: 50000.0
      energy_capacity_joules: 5760000.0
      eff_interp:
        CRateTemperature:
          data:
            grid:
              - - -5.0
                - -3.0
                - -1.0
                - -0.5
                - -0.1
                - 0.1
                - 0.5
                - 1.0
                - 2.0
                - 3.0
                - 5.0
              - - 23.0
                - 30.0
                - 45.0
                - 55.0
            values:
              - - 0.892085814015878
                - 0.91092
                - 0.929788
                - 0.929788
              - - 0.935630351894604
                - 0.946773
                - 0.957986
                - 0.957986
              - - 0.978612548997097
                - 0.982298
                - 0.986015
                - 0.986015
              - - 0.989309767361546
                - 0.991151
                - 0.993009
                - 0.993009
              - - 0.997862182940346
                - 0.99823
                - 0.998602
                - 0.998602
              - - 0.997883658588665
                - 0.998247
                - 0.998645
                - 0.998618
              - - 0.989234853052088
                - 0.991108
                - 0.993153
                - 0.993014
              - - 0.977987897893482
                - 0.98189
                - 0.986113
                - 0.985827
              - - 0.953873809588552
                - 0.962378
                - 0.971415
                - 0.970809
              - - 0.927243266086586
                - 0.941245
                - 0.955812
                - 0.954845
              - - 0.864025853742296
                - 0.892934
                - 0.921423
                - 0.919576
          strategy: Linear
          extrapolate: Clamp
      min_soc: 0.35
      max_soc: 0.9
      state:
        pwr_prop_max_watts: 0.0
        pwr_regen_max_watts: 0.0
        pwr_disch_max_watts: 0.0
        pwr_charge_max_watts: 0.0
        i: 0
        soc: 0.50003
        soc_regen_buffer: 0.0
        soc_disch_buffer: 0.0
        eff: 0.0
        soh: 0.0
        pwr_out_electrical_watts: 0.0
        pwr_out_prop_watts: 0.0
        pwr_aux_watts: 0.0
        pwr_loss_watts: 0.0
        pwr_out_chemical_watts: 0.0
        energy_out_electrical_joules: 0.0
        energy_out_prop_joules: 0.0
        energy_aux_joules: 0.0
        energy_loss_joules: 0.0
        energy_out_chemical_joules: 0.0
      save_interval: 1
    fs:
      pwr_out_max_watts: 2000000.0
      pwr_ramp_lag_seconds: 1.1
      fuel_type: ~
      energy_capacity_joules: 1601424000.0
      specific_energy_joules_per_kilogram: ~
      mass_kilograms: ~
    fc:
      thrml:
        FuelConverterThermal:
          heat_capacitance_joules_per_kelvin: 72132.17831078888
          length_for_convection_meters: 0.5427107485587468
          htc_to_amb_stop_watts_per_square_meter_kelvin: 60.7820169953251
          conductance_from_comb_watts_per_kelvin: 2178.965385428629
          max_frac_from_comb: 0.5
          tstat_te_sto_kelvin: 358.15
          tstat_te_delta_kelvin: 5.0
          tstat_interp:
            data:
              grid:
                - - 85.0
                  - 90.0
              values:
                - 0.0
                - 1.0
            strategy: Linear
            extrapolate: Clamp
          radiator_effectiveness: 168.06311964877182
          fc_eff_model:
            Exponential:
              offset: 320.1873803210462
              lag: 24.998774179607892
              minimum: 0.1927168135089094
          state:
            i: 0
            te_adiabatic_kelvin: 3153.8328742654194
            temperature_kelvin: 295.15
            tstat_open_frac: 0.0
            htc_to_amb_watts_per_square_meter_kelvin: 0.0
            pwr_thrml_to_amb_watts: 0.0
            energy_thrml_to_amb_joules: 0.0
            eff_coeff: 1.0
            pwr_thrml_fc_to_cab_watts: 0.0
            energy_thrml_fc_to_cab_joules: 0.0
            pwr_fuel_as_heat_watts: 0.0
            energy_fuel_as_heat_joules: 0.0
            pwr_thrml_to_tm_watts: 0.0
            energy_thrml_to_tm_joules: 0.0
          save_interval: ~
      mass_kilograms: ~
      specific_pwr_watts_per_kilogram: ~
      pwr_out_max_watts: 112000.0
      pwr_out_max_init_watts: 18360.655737704918
      pwr_ramp_lag_seconds: 6.1
      eff_interp_from_pwr_out:
        data:
          grid:
            - - 0.0
              - 0.005
              - 0.015
              - 0.04
              - 0.06
              - 0.1
              - 0.14
              - 0.2
              - 0.4
              - 0.6
              - 0.8
              - 1.0
          values:
            - 0.0900547945263104
            - 0.10806575343157247
            - 0.25215342467366914
            - 0.3151917808420864
            - 0.337705479473664
            - 0.35121369865261054
            - 0.3602191781052416
            - 0.3602191781052416
            - 0.3422082191999795
            - 0.3332027397473485
            - 0.32419726029471746
            - 0.3151917808420864
        strategy: Linear
        extrapolate: Error
      pwr_idle_fuel_watts: 0.0
      state:
        i: 0
        pwr_out_max_watts: 0.0
        pwr_prop_max_watts: 0.0
        eff: 0.0
        pwr_prop_watts: 0.0
        energy_prop_joules: 0.0
        pwr_aux_watts: 0.0
        energy_aux_joules: 0.0
        pwr_fuel_watts: 0.0
        energy_fuel_joules: 0.0
        pwr_loss_watts: 0.0
        energy_loss_joules: 0.0
        fc_on: false
        time_on_seconds: 0.0
      save_interval: 1
    em:
      eff_interp_achieved:
        data:
          grid:
            - - 0.0
              - 0.02
              - 0.04
              - 0.06
              - 0.08
              - 0.1
              - 0.2
              - 0.4
              - 0.6
              - 0.8
              - 1.0
          values:
            - 0.8210591042476243
            - 0.844018240527504
            - 0.8669773768073834
            - 0.889936513087263
            - 0.9014160812272026
            - 0.9128956493671425
            - 0.935854785647022
            - 0.9473343537869616
            - 0.9473343537869616
            - 0.935854785647022
            - 0.9243752175070823
        strategy: Linear
        extrapolate: Error
      eff_interp_at_max_input:
        data:
          grid:
            - - 0.0
              - 0.023696170342835454
              - 0.0461373053900192
              - 0.06742053968755037
              - 0.08874924872772037
              - 0.10954154515833676
              - 0.21370836914802546
              - 0.42223740583354036
              - 0.6333561087503105
              - 0.8548334765921018
              - 1.0818117806066543
          values:
            - 0.8210591042476243
            - 0.844018240527504
            - 0.8669773768073834
            - 0.889936513087263
            - 0.9014160812272026
            - 0.9128956493671425
            - 0.935854785647022
            - 0.9473343537869616
            - 0.9473343537869616
            - 0.935854785647022
            - 0.9243752175070823
        strategy:
          values_transform: Reciprocal
          inner: Linear
        extrapolate: Error
      pwr_out_max_watts: 39000.0
      specific_pwr_watts_per_kilogram: ~
      mass_kilograms: ~
      save_interval: 1
      state:
        i: 0
        eff: 0.0
        pwr_mech_fwd_out_max_watts: 0.0
        eff_fwd_at_max_input: 0.0
        pwr_mech_regen_max_watts: 0.0
        eff_at_max_regen: 0.0
        pwr_out_req_watts: 0.0
        energy_out_req_joules: 0.0
        pwr_elec_prop_in_watts: 0.0
        energy_elec_prop_in_joules: 0.0
        pwr_mech_prop_out_watts: 0.0
        energy_mech_prop_out_joules: 0.0
        pwr_mech_dyn_brake_watts: 0.0
        energy_mech_dyn_brake_joules: 0.0
        pwr_elec_dyn_brake_watts: 0.0
        energy_elec_dyn_brake_joules: 0.0
        pwr_loss_watts: 0.0
        energy_loss_joules: 0.0
    transmission:
      mass_kilograms: ~
      eff_interp: 0.98
      state:
        i: 0
        pwr_out_fwd_max_watts: 0.0
        pwr_out_regen_max_watts: 0.0
        eff: 0.0
        pwr_out_watts: 0.0
        energy_out_joules: 0.0
        pwr_in_watts: 0.0
        energy_in_joules: 0.0
        pwr_loss_watts: 0.0
        energy_loss_joules: 0.0
      save_interval: 1
    pt_cntrl:
      RGWDB:
        speed_soc_disch_buffer_meters_per_second: 59.54927794431647
        speed_soc_disch_buffer_coeff: 1.4370740568117162
        speed_soc_fc_on_buffer_meters_per_second: 5.115023553506799
        speed_soc_fc_on_buffer_coeff: 3.7567020585006974
        speed_soc_regen_buffer_meters_per_second: 13.4112
        speed_soc_regen_buffer_coeff: 1.0
        fc_min_time_on_seconds: 12.722580080119371
        speed_fc_forced_on_meters_per_second: 33.528
        frac_pwr_demand_fc_forced_on: 0.4216108997716131
        frac_of_most_eff_pwr_to_run_fc: 0.9464819140013936
        save_interval: ~
        temp_fc_forced_on_kelvin: 335.15
        temp_fc_allowed_off_kelvin: 338.15
        state:
          i: 0
          fc_temperature_too_low: false
          vehicle_speed_too_high: false
          on_time_too_short: false
          propulsion_power_demand: false
          propulsion_power_demand_soft: false
          aux_power_demand: false
          charging_for_low_soc: false
          soc_fc_on_buffer: 0.0
    aux_cntrl: AuxOnResPriority
    mass_kilograms: ~
    sim_params:
      res_per_fuel_lim: 0.005
      soc_balance_iter_err: 5
      balance_soc: true
      save_soc_bal_iters: false
    soc_bal_iter_history: []
    soc_bal_iters: 0
chassis:
  drag_coef: 0.24
  frontal_area_square_meters: 2.48
  wheel_rr_coef: 0.008801150703618045
  wheel_inertia_kilogram_square_meters: 0.815
  num_wheels: 4
  wheel_radius_meters: 0.33645
  tire_code: ~
  cg_height_meters: 0.53
  wheel_fric_coef: 0.7
  drive_type: FWD
  drive_axle_weight_frac: 0.59
  wheel_base_meters: 2.83972
  mass_kilograms: ~
  glider_mass_kilograms: ~
  cargo_mass_kilograms: ~
cabin:
  LumpedCabin:
    cab_shell_htc_to_amb_watts_per_square_meter_kelvin: 10.111988385072632
    cab_htc_to_amb_stop_watts_per_square_meter_kelvin: 153.22457193685642
    heat_capacitance_joules_per_kelvin: 133887.55278894224
    length_meters: 3.261651382829292
    width_meters: 1.86
    state:
      i: 0
      temperature_kelvin: 295.15
      temp_prev_kelvin: 295.15
      pwr_thrml_from_hvac_watts: 0.0
      energy_thrml_from_hvac_joules: 0.0
      pwr_thrml_from_amb_watts: 0.0
      energy_thrml_from_amb_joules: 0.0
      pwr_thrml_to_res_watts: 0.0
      energy_thrml_to_res_joules: 0.0
      reynolds_for_plate: 0.0
    save_interval: ~
hvac:
  LumpedCabin:
    te_set_kelvin: 295.15
    te_deadband_kelvin: 0.5
    p_watts_per_kelvin: 489.34499608760177
    i: 36.77964270414921
    pwr_i_max_watts: 10000.0
    d: 5.0
    pwr_thrml_max_watts: 15000.0
    frac_of_ideal_cop: 0.0778419513178728
    heat_source: FuelConverter
    pwr_aux_for_hvac_max_watts: 8000.0
    state:
      i: 0
      pwr_p_watts: 0.0
      energy_p_joules: 0.0
      pwr_i_watts: 0.0
      energy_i_joules: 0.0
      pwr_d_watts: 0.0
      energy_d_joules: 0.0
      cop: ~
      pwr_aux_for_hvac_watts: 0.0
      energy_aux_for_hvac_joules: 0.0
      pwr_thrml_hvac_to_cabin_watts: 0.0
      energy_thrml_hvac_to_cabin_joules: 0.0
      pwr_thrml_fc_to_cabin_watts: 0.0
      energy_thrml_fc_to_cabin_joules: 0.0
    save_interval: ~
mass_kilograms: 1508.195
pwr_aux_base_watts: 500.0
save_interval: 1
state:
  i: 0
  time_seconds: 0.0
  pwr_prop_fwd_max_watts: 0.0
  speed_trac_fwd_max_meters_per_second: 0.0
  pwr_prop_bwd_max_watts: 0.0
  pwr_tractive_watts: 0.0
  pwr_tractive_for_cyc_watts: 0.0
  energy_tractive_joules: 0.0
  pwr_aux_watts: 0.0
  energy_aux_joules: 0.0
  pwr_drag_watts: 0.0
  energy_drag_joules: 0.0
  pwr_accel_watts: 0.0
  energy_accel_joules: 0.0
  pwr_ascent_watts: 0.0
  energy_ascent_joules: 0.0
  pwr_rr_watts: 0.0
  energy_rr_joules: 0.0
  pwr_whl_inertia_watts: 0.0
  energy_whl_inertia_joules: 0.0
  pwr_brake_watts: 0.0
  energy_brake_joules: 0.0
  cyc_met: true
  cyc_met_overall: true
  speed_ach_meters_per_second: 0.0
  dist_meters: 0.0
  grade_curr: 0.0
  elev_curr_meters: 0.0
  air_density_kilograms_per_cubic_meter: 0.0
  mass_kilograms: .nan
