"""plant node: the world. Integrates `deprover_sim.plant_core.PlantCore` and publishes /clock,
the simulated sensors and the truth state; takes the PWM duty from /motor/pwm.

Clock modes:
* lockstep (deterministic): for each control tick n it publishes /clock t_n and the sensors
  stamped t_n, then waits for the /motor/pwm carrying stamp t_n and integrates to
  t_{n+1} = t_n + that message's control period (the onboard mode's choice; 0: the default
  rate). A PWM not there within `lockstep_timeout_s` of wall time is a fault: a LOCKSTEP_TIMEOUT
  event (repeated each timeout) while it keeps waiting; it never steps with an older duty.
  Sensors slower than the tick sample at the ticks that hold a multiple of their period
  (`ticks.sample_due`, sim time). The first tick waits for the start gate
  (`deprover_sim.lockstep.StartGate`).
* realtime: steps on a wall-clock timer at the control rate with the latest duty (for
  hardware in the loop), once the same start gate has opened.
Parameters: `PlantParams`, `RoverDescription`, `MotorModel` and `PlantNodeSettings`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState, Temperature
from std_msgs.msg import Empty

from deprover_control.enums import EventCode, Phase, Severity
from deprover_control.events import CoreEvent, lockstep_timeout
from deprover_control.motor_control import MotorModel
from deprover_control.nodes.common import (COMMAND_QOS, STATE_QOS, Health, ParameterError, declare, publisher_qos,
                                           reject_unknown_parameters, run_node, sensor_qos, set_stamp, to_ns, to_stamp)
from deprover_control.nodes.intra import DeproverNode
from deprover_control.params import spec
from deprover_control.rover import RoverDescription
from deprover_control.ticks import sample_due
from deprover_control.units import NS_PER_S, celsius, seconds_to_ns
from deprover_msgs.msg import BodyState2D, ContactSwitches, MotorPwm, RoverState, SunSensor
from deprover_sim.errors import UsageError
from deprover_sim.lockstep import StartGate
from deprover_sim.plant_core import PlantCore, PlantParams

WALL_POLL_S = 0.005                # wall-clock period of the lockstep timeout / start-gate check


def system_subscriber_count(node: Node, topic: str) -> int:
    """Subscriptions on `topic` of the system: the DDS readers (viewers, icd.VIEWER_NODES, not
    counted) and, composed, the in-process readers of the node's `intra` delivery."""
    from deprover_sim.icd import VIEWER_NODES
    intra = getattr(node, 'intra', None)
    composed = intra.count(topic) if intra is not None else 0
    return composed + sum(1 for info in node.get_subscriptions_info_by_topic(topic)
                          if info.node_name not in VIEWER_NODES)


@dataclass(frozen=True)
class PlantNodeSettings:
    """Clock, rates and start-up of the plant node."""

    control_rate_hz: float = spec(50.0, 'control tick rate', 'Hz', lo=1.0, hi=1000.0)
    clock_mode: str = spec('lockstep', 'lockstep (deterministic, as fast as the graph) or realtime (paced '
                                       'to the wall clock)', choices=('lockstep', 'realtime'))
    lockstep_timeout_s: float = spec(8.0, "wall time to wait for the tick's /motor/pwm before it is a fault", 's',
                                     lo=0.01, hi=600.0)
    max_period_s: float = spec(60.0, 'longest control period the plant accepts from the onboard mode', 's',
                               lo=0.001, hi=3600.0)
    max_sim_time_s: float = spec(0.0, 'stop after this sim time (0: run until stopped)', 's', lo=0.0)
    start_delay_s: float = spec(0.0, 'wall time before the first tick', 's', lo=0.0, hi=3600.0)
    wait_for_peers: bool = spec(False, 'first tick once every ICD subscriber of the plant topics is there')
    extra_subscribers: int = spec(0, '... and this many more per topic (1: the bag recorder)', lo=0, hi=100)
    wait_for_start: bool = spec(False, 'first tick only after /mission/start (the orchestrator has queued its goals)')
    reliable_sensors: bool = spec(True, 'sensor topics reliable (lockstep: every tick must arrive)')
    truth_rate_hz: float = spec(50.0, '/truth/rover_state rate', 'Hz', lo=0.01, hi=1000.0)
    clock_every_ticks: int = spec(5, 'publish /clock every N control periods of sim time (timers need >= 10 Hz)',
                                  lo=1, hi=1000)
    inject_nan_imu_tick: int = spec(-1, 'fault injection: NaN gyro at this tick (-1: never)', lo=-1)
    inject_silent_sensor: str = spec('', 'fault injection: this sensor topic goes silent at inject_silent_tick',
                                     choices=('', '/imu', '/joint_states', '/temperature', '/sun_sensor',
                                              '/contact_switches'))
    inject_silent_tick: int = spec(-1, 'fault injection: the tick from which inject_silent_sensor publishes '
                                       'nothing (-1: never)', lo=-1)
    inject_hinge_stall_tick: int = spec(-1, 'fault injection: the hinge jams at its angle at this tick, no motor '
                                            'torque reaches it (-1: never)', lo=-1)


def _new_imu() -> Imu:
    # orientation: the gyro's integrated angle about +Y (its delta-angles; covariance unknown: zeros)
    imu = Imu()
    imu.header.frame_id = 'body_b'
    return imu


def _new_joint() -> JointState:
    return JointState(name=['hinge'], position=[0.0], velocity=[0.0], effort=[0.0])


def _fill_body(msg: BodyState2D, b) -> None:
    msg.x_m, msg.z_m, msg.pitch_rad, msg.vx_mps, msg.vz_mps, msg.omega_radps = b


class PlantNode(DeproverNode):
    # the config classes whose parameters it declares (also listed by --help)
    PARAMETERS = (PlantParams, RoverDescription, MotorModel, PlantNodeSettings)

    def __init__(self, **kwargs) -> None:
        super().__init__('plant', **kwargs)
        reject_unknown_parameters(self, *self.PARAMETERS)
        rover = declare(self, RoverDescription)
        motor = declare(self, MotorModel)
        world = declare(self, PlantParams)
        s = declare(self, PlantNodeSettings)
        try:
            self.core = PlantCore(world.plant_config(rover, motor))
            self.core.warm_up()          # the compiled core ready before the heartbeat starts
        except (UsageError, ValueError) as err:
            raise ParameterError(str(err)) from err
        self.dt_ns = int(round(NS_PER_S / s.control_rate_hz))
        self.mode = s.clock_mode
        self.timeout_s = s.lockstep_timeout_s
        self.max_sim_ns = seconds_to_ns(s.max_sim_time_s)
        self.sun_period_ns = rover.sun_period_ns
        self.temp_period_ns = rover.temperature_period_ns
        self.truth_period_ns = int(round(NS_PER_S / s.truth_rate_hz))
        self.clock_period_ns = s.clock_every_ticks * self.dt_ns
        self.max_period_ns = seconds_to_ns(s.max_period_s)
        self.nan_imu_tick = s.inject_nan_imu_tick
        if bool(s.inject_silent_sensor) != (s.inject_silent_tick >= 0):
            raise ParameterError('parameters inject_silent_sensor and inject_silent_tick go together: a topic and '
                                 f'a tick >= 0, or neither (got {s.inject_silent_sensor!r}, {s.inject_silent_tick})')
        self.silent = (s.inject_silent_sensor, s.inject_silent_tick)
        self.hinge_stall_tick = s.inject_hinge_stall_tick
        self.prev_ns: int | None = None          # stamp of the previous tick published
        self.period_ns = self.dt_ns              # the next step, from the tick's /motor/pwm
        sq = sensor_qos(s.reliable_sensors)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', publisher_qos(COMMAND_QOS))
        self.imu_pub = self.create_publisher(Imu, '/imu', publisher_qos(sq))
        self.sun_pub = self.create_publisher(SunSensor, '/sun_sensor', publisher_qos(sq))
        self.joint_pub = self.create_publisher(JointState, '/joint_states', publisher_qos(sq))
        self.temp_pub = self.create_publisher(Temperature, '/temperature', publisher_qos(sq))
        self.contact_pub = self.create_publisher(ContactSwitches, '/contact_switches', publisher_qos(sq))
        # the per-tick messages, built once and refilled each tick (publish serialises at once;
        # composed, a new copy each tick: `outgoing`)
        self._imu = _new_imu()
        self._joint = _new_joint()
        self._contact = ContactSwitches()
        self._truth = RoverState()
        self._truth.header.frame_id = 'world'
        self.truth_pub = self.create_publisher(RoverState, '/truth/rover_state', publisher_qos(STATE_QOS))
        self.pwm_sub = self.create_subscription(MotorPwm, '/motor/pwm', self.on_pwm, COMMAND_QOS)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.health = Health(self)
        self.health.stamp_fn = lambda: self.core.t_ns
        self.health.values_fn = self.progress
        self.duty, self.enable = 0.0, False
        self.tick = 0
        self.missed = 0
        self.awaiting: int | None = None
        self.wait_start = 0.0
        self.finished = False
        self.started = False
        self.first_tick_wall_ns: int | None = None   # steady clock at the first tick (supervisors' figure)
        self.end_wall_ns: int | None = None          # ... and at the sim-time limit
        delay_ns = seconds_to_ns(s.start_delay_s)
        self.gate = (StartGate.for_graph(s.extra_subscribers, delay_ns, s.wait_for_start) if s.wait_for_peers
                     else StartGate({}, 0, delay_ns, s.wait_for_start))
        self.go = False
        self.create_subscription(Empty, '/mission/start', self.on_start, STATE_QOS)
        self.created_ns = time.monotonic_ns()
        if self.mode == 'lockstep':
            self.create_timer(WALL_POLL_S, self.on_wall_lockstep, clock=self.wall)
        else:
            self.create_timer(self.dt_ns / NS_PER_S, self.on_wall_realtime, clock=self.wall)

    # ---------------------------------------------------------------- clock modes
    def _start_when_ready(self) -> bool:
        """Before the first tick: once the start gate opens (the graph's readers matched, the
        start delay over, /mission/start if waited for), publish the sensors at t = 0. Started?"""
        if not self.started:
            subs = {topic: system_subscriber_count(self, topic) for topic in self.gate.required}
            if not self.gate.missing(subs, self.pwm_sub.get_publisher_count(), time.monotonic_ns() - self.created_ns,
                                     self.go):
                self.started = True
                self.first_tick_wall_ns = time.monotonic_ns()
                self.publish_tick()
            return False
        return True

    def on_wall_lockstep(self) -> None:
        if self.finished or not self._start_when_ready():
            return
        if self.awaiting is not None and time.monotonic() - self.wait_start > self.timeout_s:
            self.missed += 1
            self.health.event(lockstep_timeout('/motor/pwm', self.awaiting, self.timeout_s))
            self.wait_start = time.monotonic()          # report again after another timeout

    def on_start(self, msg: Empty) -> None:
        self.go = True

    def on_wall_realtime(self) -> None:
        if not self.finished and self._start_when_ready():
            self.advance()          # (the first tick waits for the start gate too, as in lockstep)

    def on_pwm(self, msg: MotorPwm) -> None:
        if self.mode == 'lockstep' and to_ns(msg.header.stamp) != self.awaiting:
            return                                      # not the tick waited for (late or early)
        duty = msg.duty if math.isfinite(msg.duty) else 0.0
        self.duty, self.enable = max(-1.0, min(1.0, duty)), bool(msg.enable) and math.isfinite(msg.duty)
        period = int(msg.control_period_ns)
        self.period_ns = self.dt_ns if period <= 0 else min(period, self.max_period_ns)
        if self.mode == 'lockstep':
            self.advance()

    def advance(self) -> None:
        self.awaiting = None
        step_ns = self.period_ns if self.mode == 'lockstep' else self.dt_ns
        if self.max_sim_ns > 0:
            step_ns = min(step_ns, self.max_sim_ns - self.core.t_ns)
        if self.tick == self.hinge_stall_tick:
            self.core.jam_hinge()
        self.core.step(self.duty, self.enable, step_ns)
        self.tick += 1
        if self.max_sim_ns > 0 and self.core.t_ns >= self.max_sim_ns:
            self.finished = True
            self.publish_tick(final=True)
            self.health.event(CoreEvent.of(
                Severity.ACTIVITY_HI, EventCode.SIMULATION_END,
                f'simulation ended at t = {self.core.t_ns / NS_PER_S:.2f} s ({self.missed} missed ticks)',
                sim_time_s=self.core.t_ns / NS_PER_S, missed=self.missed))
            self.end_wall_ns = time.monotonic_ns()
            self.health.beat()          # the final values at once (ticking_wall_s for supervisors)
            return
        self.publish_tick()

    # ---------------------------------------------------------------- publishing
    def _publish(self, pub, msg) -> None:
        """A sensor sample, unless fault injection has silenced its topic from this tick."""
        topic, tick = self.silent
        if not (topic and pub.topic_name == topic and self.tick >= tick):
            pub.publish(msg)

    def publish_tick(self, final: bool = False) -> None:
        c, t_ns = self.core, self.core.t_ns
        prev, self.prev_ns = self.prev_ns, t_ns
        stamp = to_stamp(t_ns)
        if sample_due(prev, t_ns, self.clock_period_ns) or final:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        gyro, (ax, az) = c.imu()
        if self.tick == self.nan_imu_tick:
            gyro = math.nan
        imu = self.outgoing(self._imu)
        imu.header.stamp = stamp
        imu.angular_velocity.y = gyro
        half = 0.5 * c.imu_angle_rad
        imu.orientation.y, imu.orientation.w = math.sin(half), math.cos(half)
        imu.linear_acceleration.x, imu.linear_acceleration.z = ax, az
        self._publish(self.imu_pub, imu)
        theta, rate, torque = c.encoder(self.dt_ns / NS_PER_S)
        js = self.outgoing(self._joint)
        js.header.stamp = stamp
        js.position[0], js.velocity[0], js.effort[0] = theta, rate, torque
        self._publish(self.joint_pub, js)
        cs = self.outgoing(self._contact)
        cs.header.stamp = stamp
        cs.closed = c.contact_switches()
        self._publish(self.contact_pub, cs)
        if sample_due(prev, t_ns, self.sun_period_ns):
            angle, irr, visible = c.sun_sensor()
            sun = SunSensor(sun_angle_rad=angle, irradiance_w_m2=irr, sun_visible=visible)
            sun.header.stamp = stamp
            self._publish(self.sun_pub, sun)
        if sample_due(prev, t_ns, self.temp_period_ns):
            temp = Temperature(temperature=celsius(c.thermometer()), variance=c.cfg.thermometer.std ** 2)
            temp.header.stamp = stamp
            self._publish(self.temp_pub, temp)
        if sample_due(prev, t_ns, self.truth_period_ns) or final:
            self.truth_pub.publish(self.truth_msg())
        if self.mode == 'lockstep' and not final:
            self.awaiting = t_ns
            self.wait_start = time.monotonic()

    def progress(self) -> dict[str, str]:
        """The heartbeat's values: where the simulation is (for supervisors; not tick data)."""
        tr = self.core.truth
        ticking = '' if self.first_tick_wall_ns is None else \
            f'{((self.end_wall_ns or time.monotonic_ns()) - self.first_tick_wall_ns) / NS_PER_S:.6f}'
        return {'sim_time_s': f'{self.core.t_ns / NS_PER_S:.3f}', 'missed_ticks': str(self.missed),
                'ticking_wall_s': ticking,          # wall time from the first tick (to the end, once finished)
                'com_x_m': f'{tr.com[0]:.6f}', 'temperature_c': f'{celsius(tr.temperature_k):.3f}',
                'finished': str(self.finished).lower(),
                'steps_rest_ballistic_dae': '/'.join(str(v) for v in self.core.path_counts.values())}

    def truth_msg(self) -> RoverState:
        """The truth sample (one message refilled, or a new copy when composed: `outgoing`)."""
        tr, msg = self.core.truth, self.outgoing(self._truth)
        _fill_body(msg.body_a, tr.body_a)
        _fill_body(msg.body_b, tr.body_b)
        msg.hinge_angle_rad, msg.hinge_rate_radps, msg.motor_torque_nm = tr.hinge_rad, tr.hinge_rate_radps, tr.torque_nm
        msg.com_x_m, msg.com_z_m, msg.com_vx_mps, msg.com_vz_mps = tr.com
        msg.contact_fx_n, msg.contact_fz_n = tr.contact_fx_n, tr.contact_fz_n
        msg.ground_fx_n, msg.ground_fz_n = sum(tr.contact_fx_n), sum(tr.contact_fz_n)
        msg.phase = int(Phase.ON_GROUND if tr.in_contact else Phase.IN_FLIGHT)
        msg.attitude_rad, msg.radiator_exposure, msg.temperature_k = tr.attitude_rad, tr.exposure, tr.temperature_k
        msg.hops_completed = tr.hops_completed
        set_stamp(msg.header.stamp, tr.t_ns)
        return msg


def main(args=None) -> int:
    return run_node(PlantNode, args, usage=__doc__, parameters=PlantNode.PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())
