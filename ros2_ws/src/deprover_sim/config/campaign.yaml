# A dispersion campaign: `scripts/deprover campaign --config <this file> [--samples N]`.
# Each parameter: uniform {low, high}, normal {mean, std, low, high} (truncated), loguniform
# {low, high}, fixed {value} (or the bare value), choice {values, weights} (deploy only).
# Unnamed parameters keep their defaults (deprover_sim/campaign/spec.py, PARAMETERS: default and range of each).
campaign:
  name: dispersion
  seed: 1
  samples: 200
  parameters:
    torque_nm: {dist: normal, mean: 1.0e-3, std: 1.5e-4, low: 6.0e-4, high: 1.4e-3}   # the motor's actual torque
    mu_static: {dist: uniform, low: 0.4, high: 0.7}
    mu_dynamic: {dist: uniform, low: 0.25, high: 0.4}
    stiffness_n_per_m: {dist: loguniform, low: 3.0e+3, high: 3.0e+4}
    damping_ns_per_m: {dist: loguniform, low: 30.0, high: 300.0}
    slope_deg: {dist: uniform, low: -10.0, high: 10.0}
    gravity_g: {dist: loguniform, low: 5.0e-5, high: 2.0e-4}
    body_radius_m: 50.0
    deploy: {dist: choice, values: [A, B], weights: [0.7, 0.3]}
