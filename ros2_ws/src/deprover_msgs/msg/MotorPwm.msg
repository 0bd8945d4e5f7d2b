# PWM output of the motor driver to the DC motor H-bridge.
std_msgs/Header header          # stamp = sim time of the control tick this duty belongs to
float64 duty                    # signed PWM duty in [-1, 1]: +1 full supply voltage opening [-]
bool enable                     # false: H-bridge disabled (motor coasts, duty ignored)
uint64 tick                     # control tick index this output answers (lockstep) [-]
uint64 control_period_ns        # the tick's command's control_period_ns, passed on to the plant [ns]
