# plant node (the world). Every parameter and its default is declared once, in the config
# dataclasses (deprover_sim.plant_core.PlantParams, deprover_control.rover.RoverDescription,
# deprover_control.motor_control.MotorModel, deprover_sim.nodes.plant.PlantNodeSettings);
# docs/PARAMETERS.md lists them. This file holds only deliberate overrides.
plant:
  ros__parameters:
    use_sim_time: false            # the plant makes sim time (/clock)
