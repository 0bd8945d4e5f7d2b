"""The closed sets of the interfaces, defined once (each held against its .msg/.srv/.action
constants by tests/control/test_enums_match_interfaces.py).

| enum | interface constants |
|---|---|
| ControllerStateId | ControllerState.msg (CLOSED, HOP, ...) |
| Severity | Event.msg (DIAGNOSTIC .. COMMAND) |
| EventCode | Event.msg CODE_* |
| Opcode, Status | Command.srv request and response |
| MotorMode | DeploymentCommand.msg MODE_* |
| HopMode, HopStart | Hop.action goal MODE_*, START_* |
| Phase | AttitudeEstimate.msg and RoverState.msg PHASE_* |
| RestingAttitude | AttitudeEstimate.msg RESTING_* |
"""
from __future__ import annotations

from enum import IntEnum


class ControllerStateId(IntEnum):
    """State of the thermal-controller state machine (the paper's Fig. 2)."""

    CLOSED = 0
    HOP = 1
    OPEN = 2
    CLOSE_BEFORE_LANDING = 3
    SAFE = 4
    FLIGHT_CLOSED = 5
    REST_OPEN = 6


class Severity(IntEnum):
    """Event severity (F Prime style)."""

    DIAGNOSTIC = 0
    ACTIVITY_LO = 1
    ACTIVITY_HI = 2
    WARNING_LO = 3
    WARNING_HI = 4
    FATAL = 5
    COMMAND = 6


class EventCode(IntEnum):
    """What an event is about; its named values (Event.value_names / values) are listed here."""

    NONE = 0                    # free text only
    STATE_TRANSITION = 1        # from_state, to_state
    HOP_GOAL_ACCEPTED = 2       # mode, torque_nm, target_speed_mps
    HOP_GOAL_REJECTED = 3       # mode, torque_nm, target_speed_mps
    COMMAND_RECEIVED = 4        # opcode, status, arg0, arg1, ...
    THRESHOLDS_SET = 5          # theta_th1_rad, theta_th2_rad
    SAMPLE_REJECTED = 6         # rejected_samples
    LIFTOFF = 7                 # vx_mps, vz_mps, time_to_landing_s
    TOUCHDOWN = 8
    WATCHDOG = 9                # age_s (NaN: no command yet), timeout_s
    WATCHDOG_CLEARED = 10
    STALL = 11                  # hinge_rad, target_rad, max_torque_nm, stall_time_s
    ENCODER_INVALID = 12
    COMMAND_REJECTED = 13
    LOCKSTEP_MISS = 14          # stamp_s, missed
    SIMULATION_END = 15         # sim_time_s, missed
    LOCKSTEP_TIMEOUT = 16       # stamp_s, waited_s: a tick's input did not arrive (text names topic and node)
    HOP_STARTED = 17            # queue_position (0: the head), torque_nm
    HOP_FINISHED = 18           # success (1/0), flight_time_s, liftoff_speed_mps
    GOALS_ABORTED = 19          # count: queued goals dropped (SAFE)
    HINGE_STALL = 20            # hinge_moved_rad, torque_nm, push_s: a hop's push left the hinge still (SAFE)


class Opcode(IntEnum):
    """Command.srv opcodes."""

    NOOP = 0
    SAFE = 1
    RESET = 2
    SET_THRESHOLDS = 3


class Status(IntEnum):
    """Command.srv statuses."""

    OK = 0
    VALIDATION_ERROR = 1
    EXECUTION_ERROR = 2
    BUSY = 3


class MotorMode(IntEnum):
    """DeploymentCommand.msg mode: what `target` means."""

    POSITION = 0        # target is a hinge angle [rad]
    TORQUE = 1          # target is a hinge torque [N m]
    OFF = 2             # motor off: the lid rests on its stop


class HopMode(IntEnum):
    """Hop.action goal mode."""

    TORQUE = 0          # constant hinge torque
    SPEED = 1           # aim at a lift-off speed
    TRAVERSE = 2        # toward target_x_m: the controller picks the manoeuvre and torque (traverse.py)


class HopStart(IntEnum):
    """Hop.action goal start: when a queued goal takes effect (at a tick, never at a wall time)."""

    NOW = 0             # at once (the controller must be CLOSED on the ground when it arrives)
    AT_TIME = 1         # at the first tick at or after start_time_s at which the rover is ready
    WHEN_SETTLED = 2    # at the first tick at which the rover is ready (CLOSED, on the ground)


class Phase(IntEnum):
    """Flight phase (estimated or true)."""

    ON_GROUND = 0
    IN_FLIGHT = 1


class RestingAttitude(IntEnum):
    """Which face of the closed rover lies on the ground (estimated from the accelerometer and
    the contact switches, never from truth). Faces in B's frame: the bottom of B; the top of A;
    the +X face (the hinge edge runs along it); the -X face."""

    UNKNOWN = 0         # moving, in flight, or the sensors disagree
    UPRIGHT = 1         # B's bottom down: the lid on top (deploy A swings the lid)
    UPSIDE_DOWN = 2     # A's top down: B on top (deploy B swings the main body)
    HINGE_SIDE = 3      # the +X face down (the hinge edge on the ground)
    FAR_SIDE = 4        # the -X face down (the hinge edge on top)
