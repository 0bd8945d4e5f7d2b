# Truth state of the simulated rover. Published by the plant for analysis and recording ONLY:
# onboard software (deprover_control) must never subscribe to it.
uint8 PHASE_ON_GROUND=0   # at least one corner in contact with the ground
uint8 PHASE_IN_FLIGHT=1   # no corner in contact

std_msgs/Header header                # stamp = sim time of this state
BodyState2D body_a                    # Body A, the deployment part (lid)
BodyState2D body_b                    # Body B, the main body
float64 hinge_angle_rad               # deployment angle theta_AB: 0 closed, pi fully open [rad]
float64 hinge_rate_radps              # d(theta_AB)/dt [rad/s]
float64 motor_torque_nm               # hinge torque applied on A (reaction on B) [N m]
float64 com_x_m                       # system centre of mass X [m]
float64 com_z_m                       # system centre of mass Z [m]
float64 com_vx_mps                    # system centre-of-mass velocity X [m/s]
float64 com_vz_mps                    # system centre-of-mass velocity Z [m/s]
float64[8] contact_fx_n               # ground force X on each corner [N]: A0..A3 then B0..B3
float64[8] contact_fz_n               # ground force Z on each corner [N], never negative
float64 ground_fx_n                   # total ground reaction force X [N]
float64 ground_fz_n                   # total ground reaction force Z [N]
uint8 phase                           # PHASE_* above
float64 attitude_rad                  # thermal attitude angle theta_R of the rover [rad]
float64 radiator_exposure             # fraction of the radiator face B1 exposed, 0..1 [-]
float64 temperature_k                 # lumped rover temperature [K]
uint32 hops_completed                 # landings counted since start [-]
