# attitude_estimator. Every parameter and its default is declared once, in the config dataclasses
# (deprover_control.estimator.EstimatorConfig, deprover_control.rover.RoverDescription,
# deprover_control.nodes.attitude_estimator.EstimatorNodeSettings);
# docs/PARAMETERS.md lists them. This file holds only deliberate overrides.
attitude_estimator:
  ros__parameters:
    use_sim_time: true             # time is the plant's /clock
