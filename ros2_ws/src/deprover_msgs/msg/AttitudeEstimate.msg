# Onboard attitude and flight-phase estimate (from IMU and sun sensor, never from truth).
uint8 PHASE_ON_GROUND=0
uint8 PHASE_IN_FLIGHT=1
uint8 RESTING_UNKNOWN=0
uint8 RESTING_UPRIGHT=1
uint8 RESTING_UPSIDE_DOWN=2
uint8 RESTING_HINGE_SIDE=3
uint8 RESTING_FAR_SIDE=4

std_msgs/Header header          # stamp = sim time of the estimate
float64 attitude_rad            # theta_R, rover attitude angle, wrapped to [0, 2 pi) [rad]
float64 rate_radps              # d(theta_R)/dt [rad/s]
float64[4] covariance           # 2x2 row-major covariance of [attitude, rate]: [rad^2, rad^2/s; rad^2/s, rad^2/s^2]
uint8 phase                     # PHASE_* above
float64 time_since_liftoff_s    # sim time since the last lift-off; NaN on the ground [s]
float64 liftoff_vx_mps          # estimated centre-of-mass velocity at lift-off, X; NaN if unknown [m/s]
float64 liftoff_vz_mps          # estimated centre-of-mass velocity at lift-off, Z; NaN if unknown [m/s]
float64 time_to_landing_s       # predicted time until touchdown; NaN if no prediction [s]
uint32 rejected_samples         # sensor samples rejected as NaN/out of range since start [-]
uint8 resting_attitude          # RESTING_* above: the face the closed rover rests on (accelerometer + contact switches)
float64 resting_confidence      # posterior of resting_attitude; with UNKNOWN, the best class's (< 0.5), 0 when not resting [-]
float64 position_x_m            # dead-reckoned system centre-of-mass x from the start point (flights and ground motion) [m]
