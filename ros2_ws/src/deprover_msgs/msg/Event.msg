# An event (F Prime style): something happened, with a severity, a code and named values.
# Tools act on `code` and `values`, never on `text` (which is for people and may be reworded).
uint8 DIAGNOSTIC=0              # debug-level detail
uint8 ACTIVITY_LO=1             # routine activity
uint8 ACTIVITY_HI=2             # important activity (state transitions, hops)
uint8 WARNING_LO=3              # anomaly, handled
uint8 WARNING_HI=4              # anomaly that changes behaviour (safe mode, watchdog)
uint8 FATAL=5                   # the component cannot continue
uint8 COMMAND=6                 # a command was received and dispatched

# codes; the named values each carries are listed after it (SI units)
uint16 CODE_NONE=0              # free text only
uint16 CODE_STATE_TRANSITION=1  # from_state, to_state (ControllerState constants)
uint16 CODE_HOP_GOAL_ACCEPTED=2 # mode, torque_nm [N m], target_speed_mps [m/s], start, start_time_s [s],
                                #   after_tick_s [s]: the last tick processed when it came (-1: none)
uint16 CODE_HOP_GOAL_REJECTED=3 # mode, torque_nm [N m], target_speed_mps [m/s]
uint16 CODE_COMMAND_RECEIVED=4  # opcode, status, after_tick_s [s], arg0, arg1, ... (Command.srv)
uint16 CODE_THRESHOLDS_SET=5    # theta_th1_rad, theta_th2_rad [rad]
uint16 CODE_SAMPLE_REJECTED=6   # rejected_samples (count since start)
uint16 CODE_LIFTOFF=7           # vx_mps, vz_mps [m/s], time_to_landing_s [s]
uint16 CODE_TOUCHDOWN=8         # (none)
uint16 CODE_WATCHDOG=9          # age_s [s] (NaN: no command yet), timeout_s [s]
uint16 CODE_WATCHDOG_CLEARED=10 # (none)
uint16 CODE_STALL=11            # hinge_rad, target_rad [rad], max_torque_nm [N m], stall_time_s [s]
uint16 CODE_ENCODER_INVALID=12  # (none)
uint16 CODE_COMMAND_REJECTED=13 # (none): an invalid deployment command
uint16 CODE_LOCKSTEP_MISS=14    # stamp_s [s], missed (count)
uint16 CODE_SIMULATION_END=15   # sim_time_s [s], missed (count)
uint16 CODE_LOCKSTEP_TIMEOUT=16 # stamp_s [s], waited_s [s]: a tick's input never came (text: topic, publisher)
uint16 CODE_HOP_STARTED=17      # queue_position, torque_nm [N m], resting_attitude, resting_confidence,
                                #   estimated_x_m [m], manoeuvre_code, thermal (1: the controller's own thermal hop)
uint16 CODE_HOP_FINISHED=18     # success (1/0), flight_time_s [s], liftoff_speed_mps [m/s]
uint16 CODE_GOALS_ABORTED=19    # count: queued hop goals dropped (SAFE)
uint16 CODE_HINGE_STALL=20      # hinge_moved_rad [rad], torque_nm [N m], push_s [s]: a hop's push torque, enough
                                #   to move the hinge against gravity, left it still (the controller goes SAFE)

std_msgs/Header header          # stamp = sim time of the event
uint32 id                       # event id, unique per source [-]
uint8 severity                  # one of the severities above
string source                   # emitting component (node name)
uint16 code                     # one of the CODE_* above
string[] value_names            # names of the values, as listed per code
float64[] values                # the values, same length as value_names [SI]
string subject                  # what it is about: a topic (LOCKSTEP_TIMEOUT: the late one; HINGE_STALL:
                                #   /joint_states, the encoder that shows it), empty if nothing in particular
string text                     # human-readable description with values and units
