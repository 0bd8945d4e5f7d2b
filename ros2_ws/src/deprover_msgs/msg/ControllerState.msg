# State of the thermal-controller state machine (the paper's Fig. 2 scenario).
uint8 CLOSED=0                  # on the surface, lid closed: radiator insulated
uint8 HOP=1                     # hop commanded: hinge driven with the hop torque until lift-off
uint8 OPEN=2                    # in flight, radiator faces space: lid open
uint8 CLOSE_BEFORE_LANDING=3    # in flight, landing predicted within the margin: lid closing
uint8 SAFE=4                    # fault or limit: lid closed and held until commanded out
uint8 FLIGHT_CLOSED=5           # in flight, radiator faces the surface (eq. 1): lid closed
uint8 REST_OPEN=6               # beyond the paper: at rest upright and hot, the lid swung slowly open onto the ground (radiator to space), or swinging back

std_msgs/Header header          # stamp = sim time
uint8 state                     # one of the constants above
float64 theta_th1_rad           # active lower attitude threshold of eq. (1) [rad]
float64 theta_th2_rad           # active upper attitude threshold of eq. (1) [rad]
float64 hysteresis_rad          # hysteresis band applied around the thresholds [rad]
float64 temp_max_k              # allowable maximum temperature [K]
float64 temp_min_k              # allowable minimum temperature [K]
float64 hinge_target_rad        # hinge angle commanded now [rad]
uint32 hops_completed           # hops completed since start [-]
string reason                   # why the machine is in this state (last transition)
