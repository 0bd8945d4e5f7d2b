# Command to the motor driver for the hinge between Body A and Body B.
uint8 MODE_POSITION=0           # target is a hinge angle [rad]
uint8 MODE_TORQUE=1             # target is a hinge torque [N m]
uint8 MODE_OFF=2                # motor off (duty 0, bridge disabled): the lid rests on its stop

std_msgs/Header header          # stamp = sim time the command was issued
uint8 mode                      # MODE_* above
float64 target                  # hinge angle [rad] (position) or torque [N m] (torque)
float64 max_torque_nm           # torque limit of the angle loop, > 0 [N m]
float64 max_rate_radps          # hinge rate limit of the angle loop, > 0 [rad/s]
uint32 sequence                 # increments with every new command [-]
uint64 control_period_ns        # time to the next control tick, chosen by the mode; 0: the plant's default rate [ns]
