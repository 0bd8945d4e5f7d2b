# motor_driver. Every parameter and its default is declared once, in the config dataclasses
# (deprover_control.motor_control.DriverConfig, deprover_control.motor_control.MotorModel,
# deprover_control.nodes.motor_driver.DriverNodeSettings);
# docs/PARAMETERS.md lists them. This file holds only deliberate overrides.
motor_driver:
  ros__parameters:
    use_sim_time: true             # time is the plant's /clock
