# plant node (the world): Table 2 rover at 1e-4 G on the 140 degC surface, Table 1 thermal model.
plant:
  ros__parameters:
    control_rate_hz: 50.0          # control tick [Hz]
    clock_mode: lockstep           # lockstep | realtime
    lockstep_timeout_s: 1.0        # wall time to wait for the tick's /motor/pwm
    max_sim_time_s: 0.0            # stop after this sim time [s]; 0 = run until stopped
    start_delay_s: 0.0             # wall time before the first tick [s]
    wait_for_peers: false          # start ticking once the estimator, controller and driver are there
    extra_subscribers: 0           # ... and this many more subscribers per sensor topic (1: the recorder)
    reliable_sensors: true         # lockstep: every tick's samples must arrive
    seed: 1
    # rover (Table 2)
    mass_kg: 1.2
    width_m: 0.12
    height_m: 0.12
    ratio_h: 0.2
    gravity_g: 0.0001
    deploy: A
    drive: current                 # current (torque source) | voltage (back-EMF)
    gear_efficiency: 1.0
    # thermal (Table 1)
    le_m: 0.2
    qr_w: 4.0
    heat_capacity_j_per_k: 1000.0
    surface_temp_c: 140.0
    initial_temp_c: 30.0
    sun_elevation_deg: 60.0
    sun_azimuth_deg: 85.0
    passive: false                 # true: radiator always exposed (no lid)
    # sensors
    sun_rate_hz: 10.0
    temperature_rate_hz: 1.0
    truth_rate_hz: 50.0
    clock_every_ticks: 1           # publish /clock every N ticks (timers need >= 10 Hz of sim time)
    gyro_noise_std: 0.0001         # rad/s
    gyro_bias: 0.0002              # rad/s
    accel_noise_std: 0.00002       # m/s^2
    accel_bias: 0.0
    sun_noise_std_deg: 0.5
    encoder_noise_std: 0.0001      # rad
    temperature_noise_std: 0.05    # K
    inject_nan_imu_tick: -1        # fault injection: NaN gyro at this tick (-1: never)
