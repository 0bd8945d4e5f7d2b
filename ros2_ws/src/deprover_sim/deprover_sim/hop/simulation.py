"""One hop from rest: push-off, lift-off, flight, touchdown, bounces (paper section 4.2).

Phases and the events that end them:
  PUSH     torque law `push_law` (constant T, or the prototype's servo) until lift-off: the
           instant no corner touches the ground any more. If the hinge reaches its end of travel
           (theta_AB = pi) first, the hinge is held there by the flight law; if the rover has
           still not left the ground `push_hold_s` later, or it stays at rest for 0.5 s (the
           torque cannot even lift the lid against its weight), there is no hop.
  FLIGHT   `flight_law` (PD to 180 deg, saturated at the hop torque) until the first touchdown.
           Once the hinge has settled (|thetad| < 1e-4 rad/s for 0.1 s: a relative equilibrium in
           which the PD torque balances the centrifugal load of the spin), the rover is a rigid
           body in uniform gravity: the rest of the flight is propagated in closed form
           (parabolic centre of mass, constant spin) and the touchdown found by root finding, so
           long flights cost no steps.
  CONTACT  after a touchdown, integrated with contact until the rover bounces (back to FLIGHT)
           or comes to rest.
Hop velocity = system centre-of-mass velocity at lift-off; hop angle = its angle from the
vertical, positive toward the hinge side. Flight time and distance run from lift-off to the
first touchdown.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Literal

import numpy as np

from deprover_sim.errors import ParameterError
from deprover_sim.hop.contact import GroundContact
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.geometry import STANDARD_GRAVITY_MPS2, RoverGeometry, check_positive, check_range
from deprover_sim.hop.motor import TorqueLaw, constant_torque, pd_to_angle
from deprover_sim.hop.multibody import N_CORNERS, TwoBodyModel

SETTLED_RADPS = 1e-4          # hinge settled: |thetad| below this ...
SETTLED_FOR_S = 0.1           # ... for this long (a relative equilibrium: spin + hinge load).
# Freezing the hinge then changes nothing of the centre-of-mass parabola (internal motion
# cannot move it) and the spin by ~1e-6 relative; see test_closed_form_flight_matches_numerical_flight.
REST_SPEED_MPS = 1e-6         # at rest: centre-of-mass speed below this ...
REST_SPIN_RADPS = 1e-5        # ... and body rates below this
REST_AFTER_S = 0.2            # ... not before this long after a touchdown
STALL_S = 0.5                 # push phase at rest this long: the torque cannot move the rover
MAX_SLOPE_RAD = math.radians(45.0)   # steepest ground: beyond, the closed rover (r = h) tips over by itself


class HopPhase(str, Enum):
    """Phase of one hop (its value is what History.phase records)."""

    PUSH = 'push'
    FLIGHT = 'flight'
    CONTACT = 'contact'


class StopReason(str, Enum):
    """Why one integration of a phase ended."""

    END = 'end'                    # the time window ran out
    LIFTOFF = 'liftoff'            # no corner touches the ground any more
    TOUCHDOWN = 'touchdown'        # a corner touched the ground
    SETTLED = 'settled'            # the hinge settled in flight: closed-form flight from here
    REST = 'rest'                  # at rest on the ground
    NO_LIFTOFF = 'no-liftoff'      # end of hinge travel reached and held without leaving the ground
    STALLED = 'stalled'            # the push cannot move the rover


class EndReason(str, Enum):
    """How a hop simulation ended (HopResult.end_reason)."""

    NO_LIFTOFF = 'no-liftoff'          # the push ended without a lift-off (end of travel held, or stalled)
    FIRST_TOUCHDOWN = 'first-touchdown'   # at the first touchdown (to_rest off)
    REST = 'rest'                      # at rest on the ground after the bounces
    MAX_BOUNCES = 'max-bounces'        # still bouncing after max_bounces
    CONTACT_TIME = 'contact-time'      # on the ground, not at rest, after max_contact_s
    WINDOW = 'window'                  # the time window (max_time_s or max_push_s) ran out


@dataclass(frozen=True)
class HopConfig:
    """Everything one hop simulation needs (SI)."""

    geometry: RoverGeometry
    push_law: TorqueLaw
    flight_law: TorqueLaw
    contact: GroundContact = GroundContact()
    gravity_mps2: float = 1e-4 * STANDARD_GRAVITY_MPS2
    slope_rad: float = 0.0                # ground inclination, > 0: descending toward +x (the world frame's)
    deploy: Literal['A', 'B'] = 'A'
    reflected_inertia_kgm2: float = 0.0
    rtol: float = 1e-6
    max_push_s: float = 600.0
    push_hold_s: float = 5.0
    to_rest: bool = True
    max_bounces: int = 20
    max_contact_s: float = 60.0
    max_time_s: float = math.inf          # end of the simulated window (drop tower: 2.5 s)
    record: bool = False
    formulation: Literal['dae', 'reduced'] = 'dae'

    def __post_init__(self) -> None:
        check_positive('gravity', self.gravity_mps2, 'm/s^2')
        check_range('slope', self.slope_rad, -MAX_SLOPE_RAD, MAX_SLOPE_RAD, 'rad', lo_open=False, hi_open=False)
        if self.deploy not in ('A', 'B'):
            raise ParameterError(f"deploy = {self.deploy!r} is not one of 'A', 'B'")
        check_range('rtol', self.rtol, 1e-13, 1e-3)


@dataclass
class History:
    """Per-step records of a hop (for the Fig. 9/10-style plots) [SI]."""

    t: list[float] = field(default_factory=list)
    com_x: list[float] = field(default_factory=list)
    com_z: list[float] = field(default_factory=list)
    com_vx: list[float] = field(default_factory=list)
    com_vz: list[float] = field(default_factory=list)
    ground_fx: list[float] = field(default_factory=list)
    ground_fz: list[float] = field(default_factory=list)
    hinge_rad: list[float] = field(default_factory=list)
    torque_nm: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)


@dataclass
class HopResult:
    """Outcome of one hop. x-quantities are positive toward the hinge side."""

    hopped: bool                          # left the ground with the centre of mass rising
    lifted_off: bool = False              # left the ground at all (also a tumble off an edge)
    liftoff_time_s: float = math.nan
    vx_mps: float = math.nan
    vz_mps: float = math.nan
    speed_mps: float = 0.0
    hop_angle_deg: float = math.nan
    spin_radps: float = math.nan          # body B angular rate at lift-off
    liftoff_x_m: float = math.nan         # centre of mass at lift-off (x toward the hinge side)
    liftoff_z_m: float = math.nan
    hinge_at_liftoff_deg: float = math.nan
    flight_time_s: float = math.nan
    distance_m: float = math.nan
    ballistic_flight_time_s: float = math.nan   # 2 v_z / g: back to the lift-off height
    ballistic_range_m: float = math.nan         # v_x * 2 v_z / g
    touchdown_time_s: float = math.nan
    bounces: int = 0
    rest_time_s: float = math.nan
    rest_x_m: float = math.nan
    rest_pitch_rad: float = math.nan      # B's pitch phi_B at rest (the resting face: resting.nearest_face)
    end_reason: str = ''                  # how the simulation ended (an EndReason value)
    rhs_evals: int = 0
    steps: int = 0
    history: History | None = None

    def summary(self) -> dict:
        """The JSON-able fields (no history)."""
        out = {k: (v.value if isinstance(v, Enum) else v) for k, v in self.__dict__.items() if k != 'history'}
        return {k: (v if not isinstance(v, float) else (float(v) if math.isfinite(v) else None))
                for k, v in out.items()}


def initial_state(model: TwoBodyModel, deploy: str) -> np.ndarray:
    """Closed rover resting on the ground in static equilibrium: the bottom corners sunk
    M g_z/(2k) and, on a slope, their tangential springs stretched M g_x/(2k) to hold it."""
    g = model.geometry
    k = model.contact.stiffness_n_per_m
    sink = (g.total_mass_kg * model.g_z) / (2.0 * k)
    y = np.zeros(20)
    if deploy == 'A':   # B on the ground, A on top
        y[0:6] = [0.0, g.height_b_m + 0.5 * g.height_a_m - sink, 0.0, 0.0, 0.5 * g.height_b_m - sink, 0.0]
    else:               # reversed: A on the ground, B on top, both turned by pi
        y[0:6] = [0.0, 0.5 * g.height_a_m - sink, math.pi, 0.0, g.height_a_m + 0.5 * g.height_b_m - sink, math.pi]
    for i, z in enumerate(model.corner_heights(y)):
        if z < 0.0:
            y[12 + i] = g.total_mass_kg * model.g_x / (2.0 * k)
    return y


def resting_state(model: TwoBodyModel, pitch_rad: float) -> np.ndarray:
    """The closed rover with B at pitch phi_B = pitch_rad, its lowest corners just touching the
    ground (sunk 1 um), at rest: a start for a face other than B's bottom or A's top (let the
    contact settle before using it)."""
    g = model.geometry
    c, s = math.cos(pitch_rad), math.sin(pitch_rad)
    lift = 0.5 * (g.height_a_m + g.height_b_m)
    y = np.zeros(20)
    y[2] = y[5] = pitch_rad
    y[3], y[4] = 0.0, 0.0
    y[0], y[1] = -s * lift, c * lift
    low = min(model.corner_heights(y))
    y[1] -= low + 1e-6
    y[4] -= low + 1e-6
    return y


class HopSimulation:
    """Runs the phases of one hop on the contact dynamics (DAE or reduced)."""

    def __init__(self, cfg: HopConfig) -> None:
        self.cfg = cfg
        self.model = TwoBodyModel(cfg.geometry, cfg.contact, cfg.gravity_mps2, cfg.reflected_inertia_kgm2,
                                  slope_rad=cfg.slope_rad)
        self.dyn = ContactDynamics(self.model, cfg.push_law, cfg.formulation, cfg.rtol)
        self.phase = HopPhase.PUSH
        self.hist = History() if cfg.record else None
        self.side = 1.0 if cfg.deploy == 'A' else -1.0
        self.endstop_time = math.inf       # when the push reached the end of hinge travel
        self.still_since = 0.0             # push phase: since when the rover is at rest
        self.settle_since = math.inf       # flight phase: since when the hinge is settled
        self.contact_start = 0.0           # contact phase: time of the touchdown

    @property
    def stats(self):
        return self.dyn.stats

    # ---------------------------------------------------------------- events
    def phase_guards(self, t: float, y: np.ndarray, pen: float, zmin: float) -> np.ndarray:
        """[phase guard (lift-off in push/contact, touchdown in flight), end of hinge travel]."""
        g = np.ones(2)
        g[0] = pen if self.phase in (HopPhase.PUSH, HopPhase.CONTACT) else zmin
        if self.phase == HopPhase.PUSH and self.dyn.law is self.cfg.push_law:
            theta, _ = self.model.hinge(self.dyn.full(y))
            g[1] = math.pi - theta
        return g

    def on_phase_event(self, t: float, y: np.ndarray, triggered: np.ndarray) -> str | None:
        if triggered[1]:                          # end of hinge travel during the push
            self.dyn.use_law(self.cfg.flight_law)
            self.endstop_time = t
        if triggered[0]:
            return StopReason.LIFTOFF if self.phase in (HopPhase.PUSH, HopPhase.CONTACT) else StopReason.TOUCHDOWN
        return None

    def on_step(self, t: float, y: np.ndarray) -> str | None:
        yf = self.dyn.full(y)
        if self.hist is not None:
            self._record(t, yf)
        if self.phase == HopPhase.FLIGHT:
            _, thd = self.model.hinge(yf)
            if abs(thd) >= SETTLED_RADPS:
                self.settle_since = math.inf
            elif self.settle_since == math.inf:
                self.settle_since = t
            elif t - self.settle_since >= SETTLED_FOR_S:
                return StopReason.SETTLED
        elif self.phase == HopPhase.CONTACT:
            if t - self.contact_start > REST_AFTER_S and self._at_rest(yf):
                return StopReason.REST
        elif self.phase == HopPhase.PUSH:
            if self.dyn.law is not self.cfg.push_law and t - self.endstop_time > self.cfg.push_hold_s:
                return StopReason.NO_LIFTOFF
            if self._at_rest(yf):
                if t - self.still_since > STALL_S:
                    return StopReason.STALLED
            else:
                self.still_since = t
        return None

    def _at_rest(self, yf: np.ndarray) -> bool:
        _, _, vx, vz = self.model.com(yf)
        return math.hypot(vx, vz) < REST_SPEED_MPS and abs(yf[8]) < REST_SPIN_RADPS and abs(yf[11]) < REST_SPIN_RADPS

    def _record(self, t: float, yf: np.ndarray) -> None:
        h = self.hist
        forces, tau = self.model.ground_forces(t, yf, self.dyn.modes, self.dyn.law)
        x, z, vx, vz = self.model.com(yf)
        h.t.append(t)
        h.com_x.append(self.side * x)
        h.com_z.append(z)
        h.com_vx.append(self.side * vx)
        h.com_vz.append(vz)
        h.ground_fx.append(self.side * sum(f[0] for f in forces))
        h.ground_fz.append(sum(f[1] for f in forces))
        h.hinge_rad.append(float(yf[5] - yf[2]))
        h.torque_nm.append(tau)
        h.phase.append(self.phase.value)

    def _run(self, t: float, y: np.ndarray, t_end: float) -> tuple[float, np.ndarray, str]:
        res = self.dyn.integrate(t, y, t_end, h0=1e-4, extra_guards=self.phase_guards,
                                 on_extra_event=self.on_phase_event, on_step=self.on_step)
        return res.t, res.y, res.reason

    # ---------------------------------------------------------------- the hop
    def run(self) -> HopResult:
        cfg = self.cfg
        y = self.dyn.own(initial_state(self.model, cfg.deploy))
        self.dyn.set_modes_from_heights(y)
        t, y, reason = self._run(0.0, y, min(cfg.max_push_s, cfg.max_time_s))
        if reason != StopReason.LIFTOFF:
            return self._result(HopResult(hopped=False, end_reason=EndReason.NO_LIFTOFF if reason in (
                StopReason.NO_LIFTOFF, StopReason.STALLED) else EndReason.WINDOW))
        yf = self.dyn.full(y)
        x0, z0, vx, vz = self.model.com(yf)
        out = HopResult(hopped=True, liftoff_time_s=t, vx_mps=self.side * vx, vz_mps=vz,
                        speed_mps=math.hypot(vx, vz),
                        hop_angle_deg=math.degrees(math.atan2(self.side * vx, vz)),
                        spin_radps=self.side * float(yf[11]), liftoff_x_m=self.side * x0, liftoff_z_m=z0,
                        hinge_at_liftoff_deg=math.degrees(yf[5] - yf[2]))
        t_b = out.ballistic_flight_time_s = 2.0 * vz / self.model.g_z
        out.ballistic_range_m = out.vx_mps * t_b + 0.5 * self.side * self.model.g_x * t_b * t_b
        if vz <= 0.0:
            # the last corner left while the centre of mass was moving down: the rover tumbled
            # off an edge rather than hopped
            out.hopped = False
        out.lifted_off = True
        t_lift = t
        self.dyn.use_law(cfg.flight_law)
        first = True
        out.end_reason = EndReason.FIRST_TOUCHDOWN
        while True:
            t, y, touched = self._fly(t, y)
            if not touched:
                out.end_reason = EndReason.WINDOW
                break
            if first:
                xf, _, _, _ = self.model.com(self.dyn.full(y))
                out.touchdown_time_s = t
                out.flight_time_s = t - t_lift
                out.distance_m = self.side * (xf - x0)
                first = False
            else:
                out.bounces += 1
            if not cfg.to_rest or out.bounces >= cfg.max_bounces:
                out.end_reason = EndReason.FIRST_TOUCHDOWN if not cfg.to_rest else EndReason.MAX_BOUNCES
                break
            self.phase = HopPhase.CONTACT
            self.contact_start = t
            t, y, reason = self._run(t, y, min(t + cfg.max_contact_s, cfg.max_time_s))
            if reason != StopReason.LIFTOFF:
                if reason == StopReason.REST:
                    yf = self.dyn.full(y)
                    out.rest_time_s = t
                    out.rest_x_m = self.side * self.model.com(yf)[0]
                    out.rest_pitch_rad = math.remainder(float(yf[5]), 2 * math.pi)
                out.end_reason = EndReason.REST if reason == StopReason.REST else EndReason.CONTACT_TIME
                break
        return self._result(out)

    def _fly(self, t: float, y: np.ndarray) -> tuple[float, np.ndarray, bool]:
        """From lift-off to the next touchdown (True) or the end of the window (False):
        numerically, then in closed form once the hinge has settled."""
        self.phase = HopPhase.FLIGHT
        self.settle_since = math.inf
        self.dyn.release_all(y)
        t, y, reason = self._run(t, y, min(t + 1e6, self.cfg.max_time_s))
        if reason == StopReason.SETTLED:
            t_td, yf = rigid_flight(self.model, t, self.dyn.full(y))
            if t_td > self.cfg.max_time_s:
                return t, y, False
            t, y = t_td, self.dyn.own(yf)
            if self.hist is not None:
                self._record(t, yf)
            return t, y, True
        return t, y, reason == StopReason.TOUCHDOWN

    def _result(self, out: HopResult) -> HopResult:
        out.rhs_evals = self.stats.rhs_evals
        out.steps = self.stats.steps
        out.history = self.hist
        return out


def _rigid_motion(model: TwoBodyModel, y: np.ndarray):
    """The rover as one rigid body: (centre of mass x, z, vx, vz, offsets of A and B from it,
    spin omega = L_com / I_com)."""
    m_a, m_b = model.ma, model.mb
    xc, zc, vxc, vzc = model.com(y)
    ra = np.array([y[0] - xc, y[1] - zc])
    rb = np.array([y[3] - xc, y[4] - zc])
    va = np.array([y[6] - vxc, y[7] - vzc])
    vb = np.array([y[9] - vxc, y[10] - vzc])
    l_com = (model.ja * y[8] + model.jb * y[11] + m_a * (ra[0] * va[1] - ra[1] * va[0])
             + m_b * (rb[0] * vb[1] - rb[1] * vb[0]))
    inertia = model.ja + model.jb + m_a * ra @ ra + m_b * rb @ rb
    return xc, zc, vxc, vzc, ra, rb, l_com / inertia


def rigid_state(model: TwoBodyModel, y: np.ndarray, dt: float) -> np.ndarray:
    """The DAE state dt later of a rover moving as one rigid body in uniform gravity (no
    contact): parabolic centre of mass, constant spin, hinge frozen, contact springs relaxed."""
    xc, zc, vxc, vzc, ra, rb, omega = _rigid_motion(model, y)
    gx, gz = model.g_x, model.g_z
    ca, sa = math.cos(omega * dt), math.sin(omega * dt)
    xcn, zcn = xc + vxc * dt + 0.5 * gx * dt * dt, zc + vzc * dt - 0.5 * gz * dt * dt
    vxn, vzn = vxc + gx * dt, vzc - gz * dt
    out = y.copy()
    for k, r0 in ((0, ra), (1, rb)):
        r = np.array([ca * r0[0] - sa * r0[1], sa * r0[0] + ca * r0[1]])
        out[3 * k] = xcn + r[0]
        out[3 * k + 1] = zcn + r[1]
        out[3 * k + 2] = y[3 * k + 2] + omega * dt
        out[6 + 3 * k] = vxn - omega * r[1]
        out[6 + 3 * k + 1] = vzn + omega * r[0]
        out[6 + 3 * k + 2] = omega
    out[12:20] = 0.0
    return out


def rigid_flight(model: TwoBodyModel, t0: float, y: np.ndarray) -> tuple[float, np.ndarray]:
    """Closed-form flight of the rover as one rigid body until a corner touches z = 0.

    Centre of mass: X(t) = X0 + V0 t + g t^2 / 2 (g in the ground's frame); spin Omega = L_com / I_com
    (conserved).
    Returns the touchdown time and the DAE state there.
    """
    dt = rigid_touchdown_dt(model, y)
    return t0 + dt, rigid_state(model, y, dt)


def rigid_touchdown_dt(model: TwoBodyModel, y: np.ndarray, horizon_s: float = math.inf) -> float:
    """Time from state y to the first touchdown of the rigid rover (a corner at z = 0) [s];
    inf when none comes within horizon_s (a plant tick asks only about its own interval)."""
    xc, zc, vxc, vzc, ra, rb, omega = _rigid_motion(model, y)
    g = model.g_z                  # the height above the ground plane falls with the normal component
    # corner offsets from the COM at t0, per body
    offsets = []
    for body, c in model.corners:
        phi = y[3 * body + 2]
        r0 = ra if body == 0 else rb
        offsets.append((r0[0] + math.cos(phi) * c[0] - math.sin(phi) * c[1],
                        r0[1] + math.sin(phi) * c[0] + math.cos(phi) * c[1]))
    off = np.array(offsets)
    ox, oz = off[:, 0].tolist(), off[:, 1].tolist()

    def zmin(dt: float) -> float:
        ca, sa = math.cos(omega * dt), math.sin(omega * dt)
        zc_t = zc + vzc * dt - 0.5 * g * dt * dt
        return min(zc_t + sa * a + ca * b for a, b in zip(ox, oz))

    # bracket: sample so the body turns <= 0.05 rad per sample and the fall to 1 m below the
    # ground takes >= 200 samples; the first sample below the ground brackets the touchdown
    t_fall = (vzc + math.sqrt(vzc * vzc + 2 * g * max(zc, 0.0) + 2 * g * 1.0)) / g
    dt_max = min(0.05 / max(abs(omega), 1e-12), t_fall / 200.0)
    t_end = min(t_fall, horizon_s)
    n = int(math.ceil(t_end / dt_max)) + 1
    ts = np.linspace(0.0, t_end, n)
    ca, sa = np.cos(omega * ts), np.sin(omega * ts)
    z = (zc + vzc * ts - 0.5 * g * ts * ts)[:, None] + sa[:, None] * off[None, :, 0] + ca[:, None] * off[None, :, 1]
    below = np.flatnonzero(z.min(axis=1) < 0.0)
    if not below.size and t_end < t_fall:
        return math.inf
    k = int(below[0]) if below.size else n - 1
    lo = float(ts[max(k - 1, 0)])
    hi = float(ts[k])
    if zmin(lo) <= 0:
        return lo
    # bisection to 1e-12 s (zmin(lo) > 0 >= zmin(hi))
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:          # the floats between them are used up
            break
        lo, hi = (mid, hi) if zmin(mid) > 0.0 else (lo, mid)
    return hi


def hinge_inertia_in_flight(geometry: RoverGeometry, theta_rad: float = math.pi,
                            reflected_inertia_kgm2: float = 0.0) -> float:
    """Effective inertia of the hinge coordinate of the free two-body system [kg m^2]:
    1 / (M_r^-1)[theta, theta] of the reduced mass matrix at hinge angle theta."""
    return TwoBodyModel(geometry, GroundContact(), 1.0, reflected_inertia_kgm2).hinge_inertia(theta_rad)


def flight_law_for(geometry: RoverGeometry, torque_limit_nm: float, target_rad: float = math.pi,
                   natural_freq_radps: float = 4.0, reflected_inertia_kgm2: float = 0.0) -> TorqueLaw:
    """Section 4.2 after lift-off: PD to the target, critically damped (natural frequency
    4 rad/s) on the effective hinge inertia of the free rover, saturated at the hop torque."""
    j_eff = hinge_inertia_in_flight(geometry, target_rad, reflected_inertia_kgm2)
    kp = j_eff * natural_freq_radps ** 2
    kd = 2.0 * j_eff * natural_freq_radps
    return pd_to_angle(target_rad, kp, kd, torque_limit_nm)


def nominal_config(geometry: RoverGeometry, torque_nm: float, **kwargs) -> HopConfig:
    """Section 4.2: constant torque until lift-off, then PD to 180 deg."""
    check_range('torque', torque_nm, 0.0, 100.0, 'N m', lo_open=False)
    return HopConfig(geometry=geometry, push_law=constant_torque(torque_nm),
                     flight_law=flight_law_for(geometry, torque_nm), **kwargs)


def simulate_hop(cfg: HopConfig) -> HopResult:
    """Simulate one hop (see the module docstring)."""
    return HopSimulation(cfg).run()
