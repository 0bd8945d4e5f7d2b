# Three hops on the 140 degC surface (Table 1 and 2 conditions): each a Hop action goal of
# 1e-3 N m once the rover has settled, 400 s of sim time. (The first wave's default mission.)
#   scripts/deprover mission --config ros2_ws/src/deprover_sim/config/daytime_hops.yaml
mission:
  name: daytime-hops
  hops: 3                      # Hop goals, one after the other (each once the rover has settled)
  target_distance_m: 1.0       # report whether the rover got this far from its start [m]; 0: none
  hop_torque_nm: 0.001         # Table 2 torque
  duration_s: 400.0            # sim-time limit [s]
  realtime: false              # lockstep (fast, deterministic); true: paced to the wall clock
  heartbeat_timeout_s: 5.0     # wall time without a heartbeat that counts as a dead node
  startup_timeout_s: 60.0
  hop_timeout_s: 600.0         # wall time for one hop's result
  node_overrides:              # parameters on top of each node's YAML
    plant: {truth_rate_hz: 10.0, clock_every_ticks: 5}
