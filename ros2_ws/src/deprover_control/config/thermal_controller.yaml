# thermal_controller: state machine of Fig. 2 with the law of eq. (1)-(2).
thermal_controller:
  ros__parameters:
    use_sim_time: true
    reliable_sensors: true
    # thresholds of the thermal module for L_E = 0.2 m, Q_R = 4 W (scripts/deprover thresholds);
    # tests/test_nodes.py checks that these equal the thermal module's computation
    theta_th1_deg: 73.159
    theta_th2_deg: 288.450
    hysteresis_deg: 3.0
    temp_max_c: 60.0
    temp_min_c: -30.0
    cold_guard_margin_c: 10.0
    cold_release_margin_c: 15.0
    safe_temp_max_c: 75.0
    safe_temp_min_c: -35.0
    attitude_stale_s: 0.5
    temperature_stale_s: 5.0
    max_hop_torque_nm: 0.1
    speed_per_sqrt_torque: 0.724   # v = c sqrt(T), from scripts/deprover sweep torque
    escape_velocity_mps: 0.313     # R = 50 m at 1e-4 G
    close_margin_s: 8.0
    settle_s: 3.0
    max_push_s: 30.0
    lid_torque_nm: 0.005
    lid_rate_radps: 1.0
    passive: false                 # true: the passive rover (no deployment law in flight)
