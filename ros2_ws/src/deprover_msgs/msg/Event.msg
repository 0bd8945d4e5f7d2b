# An event (F Prime style): something happened, with a severity.
uint8 DIAGNOSTIC=0              # debug-level detail
uint8 ACTIVITY_LO=1             # routine activity
uint8 ACTIVITY_HI=2             # important activity (state transitions, hops)
uint8 WARNING_LO=3              # anomaly, handled
uint8 WARNING_HI=4              # anomaly that changes behaviour (safe mode, watchdog)
uint8 FATAL=5                   # the component cannot continue
uint8 COMMAND=6                 # a command was received and dispatched

std_msgs/Header header          # stamp = sim time of the event
uint32 id                       # event id, unique per source [-]
uint8 severity                  # one of the constants above
string source                   # emitting component (node name)
string text                     # human-readable description with values and units
