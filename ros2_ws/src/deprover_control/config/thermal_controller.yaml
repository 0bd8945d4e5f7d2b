# thermal_controller. Every parameter and its default is declared once, in the config dataclasses
# (deprover_control.controller.ControllerConfig, deprover_control.rover.RoverDescription,
# deprover_control.nodes.thermal_controller.ControllerNodeSettings);
# docs/PARAMETERS.md lists them. This file holds only deliberate overrides.
thermal_controller:
  ros__parameters:
    use_sim_time: true             # time is the plant's /clock
