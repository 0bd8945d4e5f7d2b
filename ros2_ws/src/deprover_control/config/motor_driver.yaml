# motor_driver: angle loop / torque mode -> PWM, with stall detection and a command watchdog.
motor_driver:
  ros__parameters:
    use_sim_time: true
    reliable_sensors: true
    drive: current                 # must match the H-bridge (plant: drive)
    stall_torque_nm: 0.00486       # Table 3
    no_load_speed_rpm: 6300.0
    torque_constant_nm_per_a: 0.00446
    gear_ratio: 275.0
    gear_efficiency: 1.0
    k_pos_per_s: 2.0
    k_rate_nms_per_rad: 0.02
    command_timeout_s: 0.5
    command_wait_s: 0.05           # lockstep: wall time to wait for the tick's command
    stall_time_s: 2.0
