# attitude_estimator: Kalman filter on [theta_R, gyro bias] with sun-sensor updates.
attitude_estimator:
  ros__parameters:
    use_sim_time: true
    reliable_sensors: true
    gravity_g: 0.0001
    sun_elevation_deg: 60.0        # ephemeris: sun direction
    sun_azimuth_deg: 85.0
    mass_a_kg: 0.24                # rover geometry (Table 2, ratio_h 0.2)
    mass_b_kg: 0.96
    width_m: 0.12
    height_a_m: 0.024
    height_b_m: 0.096
    initial_attitude_deg: 0.0      # radiator up (deploy A); 180 for deploy B
    gyro_noise_std: 0.0001
    sun_noise_std_deg: 0.5
    debounce_ticks: 2
    sun_rate_hz: 10.0              # as the plant's sun_rate_hz: the sun sample is part of those ticks
