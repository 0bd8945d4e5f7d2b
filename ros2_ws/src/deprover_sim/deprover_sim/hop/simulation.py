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
from typing import Literal

import numpy as np
from scipy.optimize import brentq

from deprover_sim.errors import ParameterError
from deprover_sim.hop.contact import FREE, SLIP, STICK, GroundContact
from deprover_sim.hop.geometry import STANDARD_GRAVITY_MPS2, RoverGeometry, check_positive, check_range
from deprover_sim.hop.integrator import Stats, Tolerances, integrate
from deprover_sim.hop.motor import TorqueLaw, constant_torque, pd_to_angle
from deprover_sim.hop.multibody import N_CORNERS, ContactModes, TwoBodyModel

SLIP_REVERSAL_MPS = 1e-5      # slip -> stick once the sliding velocity reverses by this much
SETTLED_RADPS = 1e-4          # hinge settled: |thetad| below this ...
SETTLED_FOR_S = 0.1           # ... for this long (a relative equilibrium: spin + hinge load).
# Freezing the hinge then changes nothing of the centre-of-mass parabola (internal motion
# cannot move it) and the spin by ~1e-6 relative; see test_flight_closed_form_matches_numeric.
REST_SPEED_MPS = 1e-6         # at rest: centre-of-mass speed below this ...
REST_SPIN_RADPS = 1e-5        # ... and body rates below this
STALL_S = 0.5                 # push phase at rest this long: the torque cannot move the rover


@dataclass(frozen=True)
class HopConfig:
    """Everything one hop simulation needs (SI)."""

    geometry: RoverGeometry
    push_law: TorqueLaw
    flight_law: TorqueLaw
    hinge_target_rad: float = math.pi
    contact: GroundContact = GroundContact()
    gravity_mps2: float = 1e-4 * STANDARD_GRAVITY_MPS2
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
    rhs_evals: int = 0
    steps: int = 0
    history: History | None = None

    def summary(self) -> dict:
        """The JSON-able fields (no history)."""
        out = {k: v for k, v in self.__dict__.items() if k != 'history'}
        return {k: (v if not isinstance(v, float) else (float(v) if math.isfinite(v) else None))
                for k, v in out.items()}


def initial_state(model: TwoBodyModel, deploy: str) -> np.ndarray:
    """Closed rover resting on the ground in static equilibrium (bottom corners sunk M g/(2k))."""
    g = model.geometry
    sink = (g.total_mass_kg * model.g) / (2.0 * model.contact.stiffness_n_per_m)
    y = np.zeros(20)
    if deploy == 'A':   # B on the ground, A on top
        y[0:6] = [0.0, g.height_b_m + 0.5 * g.height_a_m - sink, 0.0, 0.0, 0.5 * g.height_b_m - sink, 0.0]
    else:               # reversed: A on the ground, B on top, both turned by pi
        y[0:6] = [0.0, 0.5 * g.height_a_m - sink, math.pi, 0.0, g.height_a_m + 0.5 * g.height_b_m - sink, math.pi]
    return y


class HopSimulation:
    """Runs the phases of one hop on the DAE (or reduced) model."""

    def __init__(self, cfg: HopConfig) -> None:
        self.cfg = cfg
        self.model = TwoBodyModel(cfg.geometry, cfg.contact, cfg.gravity_mps2, cfg.reflected_inertia_kgm2)
        self.modes = ContactModes.initial()
        self.law = cfg.push_law
        self.phase = 'push'
        self.stats = Stats()
        self.hist = History() if cfg.record else None
        self.side = 1.0 if cfg.deploy == 'A' else -1.0
        k = cfg.contact
        self.k, self.c, self.mu, self.mud = k.stiffness_n_per_m, k.damping_ns_per_m, k.mu_static, k.mu_dynamic
        # One knob: absolute tolerances follow rtol (at the default rtol = 1e-6: 1 nm on
        # positions and spring deflections, 10 nm/s on velocities and rad/s on rates). Against
        # rtol = 1e-10 the nominal hop's speed differs by 3e-5 and its angle by 5e-4 deg.
        scale_pos = 1e-3 * cfg.rtol
        scale_vel = 1e-2 * cfg.rtol
        ndof = 4 if cfg.formulation == 'reduced' else 6
        self.tol = Tolerances(rtol=cfg.rtol, atol=np.array([scale_pos] * ndof + [scale_vel] * ndof + [scale_pos] * 8),
                              h_max_s=0.05)

    # ---------------------------------------------------------------- model plumbing
    def _full(self, y: np.ndarray) -> np.ndarray:
        return self.model.full_from_reduced(y) if self.cfg.formulation == 'reduced' else y

    def _own(self, y_full: np.ndarray) -> np.ndarray:
        return self.model.reduced_from_full(y_full) if self.cfg.formulation == 'reduced' else y_full

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        if self.cfg.formulation == 'reduced':
            return self.model.reduced_rhs(t, y, self.modes, self.law)
        return self.model.dae_rhs(t, y, self.modes, self.law)

    def _s_slice(self) -> slice:
        return slice(8, 16) if self.cfg.formulation == 'reduced' else slice(12, 20)

    # ---------------------------------------------------------------- events
    def guards(self, t: float, y: np.ndarray) -> np.ndarray:
        """Per-corner stick/slip guards, then the phase guard (lift-off / touchdown / end stop)."""
        yf = self._full(y)
        s = yf[12:20]
        g = np.ones(N_CORNERS + 2)
        kin = self.model.corner_kinematics(yf)
        pen = -1.0
        zmin = math.inf
        for i, (x, z, vx, vz) in enumerate(kin):
            zmin = min(zmin, z)
            if z < 0.0:
                pen = max(pen, -z)
                if self.modes.mode[i] == SLIP:
                    g[i] = vx * self.modes.slip_dir[i] + SLIP_REVERSAL_MPS
                else:
                    fz = max(0.0, self.k * (-z) - self.c * vz)
                    g[i] = self.mu * fz - abs(self.k * s[i] + self.c * vx)
        pen = max(pen, -zmin)
        if self.phase == 'world':
            pass                          # free-running world (the plant node): no phase events
        elif self.phase in ('push', 'contact'):
            g[N_CORNERS] = pen            # > 0 while some corner penetrates; < 0 once all clear
        else:
            g[N_CORNERS] = zmin           # > 0 in flight; < 0 at touchdown
        if self.phase == 'push' and self.law is self.cfg.push_law:
            theta, _ = self.model.hinge(yf)
            g[N_CORNERS + 1] = math.pi - theta
        return g

    def on_event(self, t: float, y: np.ndarray, triggered: np.ndarray) -> tuple[str | None, np.ndarray]:
        yf = self._full(y)
        kin = self.model.corner_kinematics(yf)
        ss = self._s_slice()
        for i in np.flatnonzero(triggered[:N_CORNERS]):
            x, z, vx, vz = kin[i]
            fz = max(0.0, self.k * (-z) - self.c * vz)
            if self.modes.mode[i] == SLIP:        # slip -> stick, keeping F_x continuous
                d = self.modes.slip_dir[i]
                self.modes.mode[i] = STICK
                y[ss.start + i] = (d * self.mud * fz - self.c * vx) / self.k
            else:                                 # stick -> slip
                self.modes.mode[i] = SLIP
                self.modes.slip_dir[i] = math.copysign(1.0, self.k * y[ss.start + i] + self.c * vx)
        if triggered[N_CORNERS + 1]:              # end of hinge travel during the push
            self.law = self.cfg.flight_law
            self.endstop_time = t
        if triggered[N_CORNERS]:
            return ('liftoff' if self.phase in ('push', 'contact') else 'touchdown'), y
        return None, y

    def on_step(self, t: float, y: np.ndarray) -> str | None:
        yf = self._full(y)
        ss = self._s_slice()
        for i, z in enumerate(self.model.corner_heights(yf)):
            if z >= 0.0 and self.modes.mode[i] != FREE:
                self.modes.mode[i] = FREE
                y[ss.start + i] = 0.0
            elif z < 0.0 and self.modes.mode[i] == FREE:
                self.modes.mode[i] = STICK
        if self.hist is not None:
            self._record(t, yf)
        if self.phase == 'flight':
            _, thd = self.model.hinge(yf)
            if abs(thd) >= SETTLED_RADPS:
                self.settle_since = math.inf
            elif self.settle_since == math.inf:
                self.settle_since = t
            elif t - self.settle_since >= SETTLED_FOR_S:
                return 'settled'
        elif self.phase == 'contact':
            _, _, vx, vz = self.model.com(yf)
            if (t - self.contact_start > 0.2 and math.hypot(vx, vz) < REST_SPEED_MPS
                    and abs(yf[8]) < REST_SPIN_RADPS and abs(yf[11]) < REST_SPIN_RADPS):
                return 'rest'
        elif self.phase == 'push':
            if self.law is not self.cfg.push_law and t - self.endstop_time > self.cfg.push_hold_s:
                return 'no-liftoff'
            _, _, vx, vz = self.model.com(yf)
            if math.hypot(vx, vz) < REST_SPEED_MPS and abs(yf[8]) < REST_SPIN_RADPS and abs(yf[11]) < REST_SPIN_RADPS:
                if t - self.still_since > STALL_S:
                    return 'stalled'
            else:
                self.still_since = t
        return None

    def _record(self, t: float, yf: np.ndarray) -> None:
        h = self.hist
        forces, tau = self.model.ground_forces(t, yf, self.modes, self.law)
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
        h.phase.append(self.phase)

    def _run(self, t: float, y: np.ndarray, t_end: float) -> tuple[float, np.ndarray, str]:
        res = integrate(self.rhs, t, y, t_end, self.tol, self.guards, self.on_event, self.on_step,
                        h0=1e-4, stats=self.stats)
        return res.t, res.y, res.reason

    # ---------------------------------------------------------------- the hop
    def run(self) -> HopResult:
        cfg = self.cfg
        y = self._own(initial_state(self.model, cfg.deploy))
        for i, z in enumerate(self.model.corner_heights(self._full(y))):
            self.modes.mode[i] = STICK if z < 0 else FREE
        self.endstop_time = math.inf
        self.still_since = 0.0
        t, y, reason = self._run(0.0, y, min(cfg.max_push_s, cfg.max_time_s))
        if reason != 'liftoff':
            return self._result(HopResult(hopped=False))
        yf = self._full(y)
        x0, z0, vx, vz = self.model.com(yf)
        out = HopResult(hopped=True, liftoff_time_s=t, vx_mps=self.side * vx, vz_mps=vz,
                        speed_mps=math.hypot(vx, vz),
                        hop_angle_deg=math.degrees(math.atan2(self.side * vx, vz)),
                        spin_radps=self.side * float(yf[11]), liftoff_x_m=self.side * x0, liftoff_z_m=z0,
                        hinge_at_liftoff_deg=math.degrees(yf[5] - yf[2]))
        out.ballistic_flight_time_s = 2.0 * vz / self.model.g
        out.ballistic_range_m = out.vx_mps * out.ballistic_flight_time_s
        if vz <= 0.0:
            # the last corner left while the centre of mass was moving down: the rover tumbled
            # off an edge rather than hopped
            out.hopped = False
        out.lifted_off = True
        t_lift = t
        self.law = cfg.flight_law
        first = True
        while True:
            t, y, touched = self._fly(t, y)
            if not touched:
                break
            if first:
                xf, _, _, _ = self.model.com(self._full(y))
                out.touchdown_time_s = t
                out.flight_time_s = t - t_lift
                out.distance_m = self.side * (xf - x0)
                first = False
            else:
                out.bounces += 1
            if not cfg.to_rest or out.bounces >= cfg.max_bounces:
                break
            self.phase = 'contact'
            self.contact_start = t
            t, y, reason = self._run(t, y, min(t + cfg.max_contact_s, cfg.max_time_s))
            if reason != 'liftoff':
                if reason == 'rest':
                    out.rest_time_s = t
                    out.rest_x_m = self.side * self.model.com(self._full(y))[0]
                break
        return self._result(out)

    def _fly(self, t: float, y: np.ndarray) -> tuple[float, np.ndarray, bool]:
        """From lift-off to the next touchdown (True) or the end of the window (False):
        numerically, then in closed form once the hinge has settled."""
        self.phase = 'flight'
        self.settle_since = math.inf
        for i in range(N_CORNERS):
            self.modes.mode[i] = FREE
        y[self._s_slice()] = 0.0
        t, y, reason = self._run(t, y, min(t + 1e6, self.cfg.max_time_s))
        if reason == 'settled':
            t_td, yf = rigid_flight(self.model, t, self._full(y))
            if t_td > self.cfg.max_time_s:
                return t, y, False
            t, y = t_td, self._own(yf)
            if self.hist is not None:
                self._record(t, yf)
            return t, y, True
        return t, y, reason == 'touchdown'


    def _result(self, out: HopResult) -> HopResult:
        out.rhs_evals = self.stats.rhs_evals
        out.steps = self.stats.steps
        out.history = self.hist
        return out


def rigid_flight(model: TwoBodyModel, t0: float, y: np.ndarray) -> tuple[float, np.ndarray]:
    """Closed-form flight of the rover as one rigid body until a corner touches z = 0.

    Centre of mass: X(t) = X0 + V0 t + g t^2 / 2; spin Omega = L_com / I_com (conserved).
    Returns the touchdown time and the DAE state there.
    """
    m_a, m_b = model.ma, model.mb
    m = m_a + m_b
    xc, zc, vxc, vzc = model.com(y)
    ra = np.array([y[0] - xc, y[1] - zc])
    rb = np.array([y[3] - xc, y[4] - zc])
    va = np.array([y[6] - vxc, y[7] - vzc])
    vb = np.array([y[9] - vxc, y[10] - vzc])
    l_com = (model.ja * y[8] + model.jb * y[11] + m_a * (ra[0] * va[1] - ra[1] * va[0])
             + m_b * (rb[0] * vb[1] - rb[1] * vb[0]))
    inertia = model.ja + model.jb + m_a * ra @ ra + m_b * rb @ rb
    omega = l_com / inertia
    g = model.g
    # corner offsets from the COM at t0, per body
    offsets = []
    for body, c in model.corners:
        phi = y[3 * body + 2]
        r0 = ra if body == 0 else rb
        offsets.append((r0[0] + math.cos(phi) * c[0] - math.sin(phi) * c[1],
                        r0[1] + math.sin(phi) * c[0] + math.cos(phi) * c[1]))
    off = np.array(offsets)

    def zmin(dt: float) -> float:
        ca, sa = math.cos(omega * dt), math.sin(omega * dt)
        z = zc + vzc * dt - 0.5 * g * dt * dt + sa * off[:, 0] + ca * off[:, 1]
        return float(z.min())

    # bracket: step in time so the body turns <= 0.05 rad and the COM falls <= 1 mm per sample
    t_fall = (vzc + math.sqrt(vzc * vzc + 2 * g * max(zc, 0.0) + 2 * g * 1.0)) / g
    dt_max = min(0.05 / max(abs(omega), 1e-12), t_fall / 200.0)
    n = int(math.ceil(t_fall / dt_max)) + 1
    ts = np.linspace(0.0, t_fall, n)
    ca, sa = np.cos(omega * ts), np.sin(omega * ts)
    z = (zc + vzc * ts - 0.5 * g * ts * ts)[:, None] + sa[:, None] * off[None, :, 0] + ca[:, None] * off[None, :, 1]
    below = np.flatnonzero(z.min(axis=1) < 0.0)
    k = int(below[0]) if below.size else n - 1
    lo = float(ts[max(k - 1, 0)])
    hi = float(ts[k])
    dt = brentq(zmin, lo, hi, xtol=1e-12) if zmin(lo) > 0 else lo
    # reconstruct the state at touchdown
    ca, sa = math.cos(omega * dt), math.sin(omega * dt)
    xcn, zcn = xc + vxc * dt, zc + vzc * dt - 0.5 * g * dt * dt
    vxn, vzn = vxc, vzc - g * dt
    out = y.copy()
    for k, r0 in ((0, ra), (1, rb)):
        r = np.array([ca * r0[0] - sa * r0[1], sa * r0[0] + ca * r0[1]])
        out[3 * k] = xcn + r[0]
        out[3 * k + 1] = zcn + r[1]
        out[3 * k + 2] = y[3 * k + 2] + omega * dt
        out[6 + 3 * k] = vxn - omega * r[1]
        out[6 + 3 * k + 1] = vzn + omega * r[0]
        out[6 + 3 * k + 2] = omega
    # keep the hinge exactly where it was (rigid), then lift off z = 0 by a hair
    out[12:20] = 0.0
    return t0 + dt, out


def hinge_inertia_in_flight(geometry: RoverGeometry, theta_rad: float = math.pi,
                            reflected_inertia_kgm2: float = 0.0) -> float:
    """Effective inertia of the hinge coordinate of the free two-body system [kg m^2]:
    1 / (M_r^-1)[theta, theta] of the reduced mass matrix at hinge angle theta."""
    model = TwoBodyModel(geometry, GroundContact(), 1.0, reflected_inertia_kgm2)
    ua = np.array([math.cos(-theta_rad) * geometry.hinge_in_a[0] - math.sin(-theta_rad) * geometry.hinge_in_a[1],
                   math.sin(-theta_rad) * geometry.hinge_in_a[0] + math.cos(-theta_rad) * geometry.hinge_in_a[1]])
    ub = np.array(geometry.hinge_in_b)
    jac = np.array([[1.0, 0.0, ua[1] - ub[1], -ua[1]], [0.0, 1.0, ub[0] - ua[0], ua[0]], [0.0, 0.0, 1.0, -1.0],
                    [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    m = np.diag([model.ma, model.ma, model.ja + model.jr, model.mb, model.mb, model.jb + model.jr])
    m[2, 5] = m[5, 2] = -model.jr
    return 1.0 / float(np.linalg.inv(jac.T @ m @ jac)[3, 3])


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
