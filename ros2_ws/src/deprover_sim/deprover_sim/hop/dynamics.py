"""The rover on the ground plane as one object: equations of motion + stick/slip contact events.

`ContactDynamics` owns the discrete contact state of the eight corners and everything that
changes it (paper eq. 3-5; the switching rule is in `contact`):
  * `guards` has one entry per corner whose sign change is a stick -> slip or slip -> stick
    switch, located by the integrator;
  * `on_event` applies those switches (keeping F_x continuous);
  * `on_step` sets corners FREE when they leave the ground and STICK when they touch.
Callers add guards of their own (the hop study: lift-off, touchdown, end of hinge travel) and
their own stop conditions through `integrate`; the plant node uses it with none. Nobody else
writes the contact state.
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Literal

import numpy as np

from deprover_sim.hop.contact import ContactMode
from deprover_sim.hop.integrator import A_MATRIX, E_ROW, Stats, StepResult, Tolerances, integrate, python_stages
from deprover_sim.hop.motor import TorqueLaw
from deprover_sim.hop.multibody import N_CORNERS, ContactModes, TwoBodyModel

Formulation = Literal['dae', 'reduced']
REVERSED_SLIP_S = 0.01     # a slip moving against its direction this long sticks [s]
# DEPROVER_PYTHON_CORE=1: every hop in plain Python (the reference the compiled core is held to)
PYTHON_CORE = os.environ.get('DEPROVER_PYTHON_CORE', '') not in ('', '0')
try:
    from deprover_sim.hop import compiled
except (ImportError, RuntimeError) as _err:      # no numba, or no writable cache: the Python core
    import warnings
    warnings.warn(f'deprover: the compiled hop core is not available ({_err}); hops run in plain Python')
    compiled = None
ExtraGuards = Callable[[float, np.ndarray, float, float], np.ndarray]
"""(t, y, deepest penetration [m], lowest corner height [m]) -> guard values."""


class ContactDynamics:
    """Equations of motion of the two-body rover with contact; one instance per simulation."""

    def __init__(self, model: TwoBodyModel, law: TorqueLaw, formulation: Formulation = 'dae',
                 rtol: float = 1e-6) -> None:
        self.model = model
        self.law = law
        self.formulation = formulation
        self.modes = ContactModes.initial()
        self.stats = Stats()
        k = model.contact
        self.k, self.c, self.mu, self.mud = k.stiffness_n_per_m, k.damping_ns_per_m, k.mu_static, k.mu_dynamic
        # One knob: absolute tolerances follow rtol (at the default rtol = 1e-6: 1 nm on
        # positions and spring deflections, 10 nm/s on velocities and rad/s on rates). Against
        # rtol = 1e-10 the nominal hop's speed differs by 3e-5 and its angle by 5e-4 deg.
        scale_pos = 1e-3 * rtol
        scale_vel = 1e-2 * rtol
        ndof = 4 if formulation == 'reduced' else 6
        self.tol = Tolerances(rtol=rtol, atol=np.array([scale_pos] * ndof + [scale_vel] * ndof + [scale_pos] * 8),
                              h_max_s=0.05)
        self.s_slice = slice(8, 16) if formulation == 'reduced' else slice(12, 20)
        self.reversed_since: list[float | None] = [None] * N_CORNERS   # see stick_reversed_slips
        # the compiled core (hop.compiled), for the DAE: the model as arrays, the modes mirrored
        self.compiled = compiled if formulation == 'dae' and not PYTHON_CORE and compiled is not None else None
        if self.compiled is not None:
            self._params = compiled.model_params(model)
            self._mode = np.zeros(N_CORNERS, dtype=np.int64)
            self._dir = np.zeros(N_CORNERS)
            self._mirrored: tuple[list, list] = ([], [])     # the modes the arrays hold (none yet)
            self._spec_cache = (None, None)
        self._stages_for = (None, None)          # ((rtol, atol bytes), the compiled step built for them)

    def _mirror(self) -> None:
        """The compiled core's copy of the contact state (taken at every compiled read; the
        arrays rewritten only when the modes have changed since the last read)."""
        if self.compiled is not None:
            mode, slip_dir = self.modes.mode, self.modes.slip_dir
            if mode != self._mirrored[0] or slip_dir != self._mirrored[1]:
                self._mode[:] = mode
                self._dir[:] = slip_dir
                self._mirrored = (list(mode), list(slip_dir))

    def _law_spec(self):
        """The present torque law as the compiled core takes it, or None (Python only)."""
        spec = getattr(self.law, 'spec', None) if self.compiled is not None else None
        if spec is None:
            return None
        if self._spec_cache[0] is not spec:
            self._spec_cache = (spec, (spec.kind, np.array(spec.params)))
        return self._spec_cache[1]

    def use_law(self, law: TorqueLaw) -> None:
        """Drive the hinge with this torque law from now on (the hop study switches push -> flight)."""
        self.law = law

    # ---------------------------------------------------------------- state plumbing
    def full(self, y: np.ndarray) -> np.ndarray:
        """The DAE state of an own-formulation state."""
        return self.model.full_from_reduced(y) if self.formulation == 'reduced' else y

    def own(self, y_full: np.ndarray) -> np.ndarray:
        """The own-formulation state of a DAE state."""
        return self.model.reduced_from_full(y_full) if self.formulation == 'reduced' else y_full

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        if self.formulation == 'reduced':
            return self.model.reduced_rhs(t, y, self.modes, self.law)
        spec = self._law_spec()
        if spec is not None:
            self._mirror()
            return self.compiled.dae_rhs(y, self._mode, self._dir, *self._params, *spec)
        return self.model.dae_rhs(t, y, self.modes, self.law)

    def _stages(self):
        """The integrator's compiled step (the law read at each step: it may change at an event),
        or None where the law has no spec."""
        if self._law_spec() is None:
            return None
        tol = self.tol
        key = (tol.rtol, np.asarray(tol.atol, dtype=float).tobytes())
        if self._stages_for[0] == key:          # built once per tolerance values (the plant calls per tick)
            return self._stages_for[1]
        atol, rtol = np.broadcast_to(np.asarray(tol.atol, dtype=float), (20,)).copy(), tol.rtol
        in_python = python_stages(self.rhs, tol, 20)

        def stages(t: float, y: np.ndarray, h: float, k1: np.ndarray):
            spec = self._law_spec()
            if spec is None:                    # a law without a spec took over (use_law at an event)
                return in_python(t, y, h, k1)
            self._mirror()
            return self.compiled.dp_step(t, y, h, k1, A_MATRIX, E_ROW, atol, rtol, self._mode, self._dir,
                                         *self._params, *spec)
        self._stages_for = (key, stages)
        return stages

    # ---------------------------------------------------------------- contact state
    def set_modes_from_heights(self, y: np.ndarray) -> None:
        """STICK for every corner below the ground, FREE for the others (a new contact)."""
        for i, z in enumerate(self.model.corner_heights(self.full(y))):
            self.modes.mode[i] = ContactMode.STICK if z < 0 else ContactMode.FREE

    def release_all(self, y: np.ndarray) -> None:
        """Every corner FREE and its spring relaxed (lift-off); changes y in place."""
        for i in range(N_CORNERS):
            self.modes.mode[i] = ContactMode.FREE
        y[self.s_slice] = 0.0

    def corner_guards(self, y: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Stick/slip guard per corner (< 0: switch), deepest penetration and lowest corner [m]."""
        if self.compiled is not None:
            self._mirror()
            return self.compiled.corner_guards(y, self._mode, self._dir, *self._params)
        yf = self.full(y)
        s = yf[12:20]
        g = np.ones(N_CORNERS)
        pen = -1.0
        zmin = math.inf
        for i, (x, z, vx, vz) in enumerate(self.model.corner_kinematics(yf)):
            zmin = min(zmin, z)
            if z < 0.0:
                pen = max(pen, -z)
                if self.modes.mode[i] == ContactMode.SLIP:
                    # kinetic friction opposes the sliding: stick the moment the velocity reverses
                    g[i] = vx * self.modes.slip_dir[i]
                else:
                    fz = max(0.0, self.k * (-z) - self.c * vz)
                    g[i] = self.mu * fz - abs(self.k * s[i] + self.c * vx)
        return g, max(pen, -zmin), zmin

    def switch_modes(self, y: np.ndarray, triggered: np.ndarray) -> None:
        """Apply the located stick/slip switches of the triggered corners; changes y in place."""
        kin = self.model.corner_kinematics(self.full(y))
        ss = self.s_slice
        for i in np.flatnonzero(triggered[:N_CORNERS]):
            x, z, vx, vz = kin[i]
            fz = max(0.0, self.k * (-z) - self.c * vz)
            if self.modes.mode[i] == ContactMode.SLIP:        # slip -> stick, keeping F_x continuous
                d = self.modes.slip_dir[i]
                self.modes.mode[i] = ContactMode.STICK
                y[ss.start + i] = (d * self.mud * fz - self.c * vx) / self.k
            else:                                             # stick -> slip
                self.modes.mode[i] = ContactMode.SLIP
                self.modes.slip_dir[i] = math.copysign(1.0, self.k * y[ss.start + i] + self.c * vx)

    def touch_and_leave(self, y: np.ndarray) -> None:
        """After a step: corners that left the ground become FREE (spring relaxed), corners
        that touched become STICK at the touchdown point, or SLIP at once if the tangential
        force sticking would need lies outside the friction cone; changes y in place."""
        ss = self.s_slice
        touched = False
        for i, z in enumerate(self.model.corner_heights(self.full(y))):
            if z >= 0.0 and self.modes.mode[i] != ContactMode.FREE:
                self.modes.mode[i] = ContactMode.FREE
                y[ss.start + i] = 0.0
            elif z < 0.0 and self.modes.mode[i] == ContactMode.FREE:
                self.modes.mode[i] = ContactMode.STICK
                touched = True
        if touched:
            self.slip_outside_cone(y)

    def slip_outside_cone(self, y: np.ndarray) -> None:
        """Every STICK corner whose stick force lies outside the friction cone (its guard is
        already negative, so no crossing would be located) starts slipping now."""
        if ContactMode.STICK not in self.modes.mode:
            return                              # (no corner sticks: none can be outside the cone)
        g, _, _ = self.corner_guards(y)
        outside = np.array([self.modes.mode[i] == ContactMode.STICK and g[i] < 0.0 for i in range(N_CORNERS)])
        if outside.any():
            self.switch_modes(y, outside)

    def stick_reversed_slips(self, t: float, y: np.ndarray) -> None:
        """Every SLIP corner that has moved against its slip direction for REVERSED_SLIP_S
        sticks now, F_x continuous (changes y in place). Its guard was negative from the
        stick -> slip switch on (the spring loaded one way while the corner moved the other),
        so no reversal is located; in every reference hop such a state ends by itself within
        0.3 ms, but left alone for longer the kinetic friction pushes the corner along its
        motion, and two such corners slipping opposite ways glided on for ever."""
        if ContactMode.SLIP not in self.modes.mode:
            self.reversed_since = [None] * N_CORNERS
            return
        g, _, _ = self.corner_guards(y)
        due = np.zeros(N_CORNERS, dtype=bool)
        for i in range(N_CORNERS):
            if self.modes.mode[i] != ContactMode.SLIP or g[i] >= 0.0:
                self.reversed_since[i] = None
            elif self.reversed_since[i] is None:
                self.reversed_since[i] = t
            elif t - self.reversed_since[i] >= REVERSED_SLIP_S:
                due[i] = True
                self.reversed_since[i] = None
        if due.any():
            self.switch_modes(y, due)

    # ---------------------------------------------------------------- integration
    def integrate(self, t0: float, y0: np.ndarray, t_end: float, h0: float = 1e-4,
                  extra_guards: ExtraGuards | None = None,
                  on_extra_event: Callable[[float, np.ndarray, np.ndarray], str | None] | None = None,
                  on_step: Callable[[float, np.ndarray], str | None] | None = None) -> StepResult:
        """Integrate from t0 to t_end with the contact events. `extra_guards` are appended to the
        corner guards; `on_extra_event(t, y, triggered_extra)` handles their crossings (after the
        contact switches) and may stop with a reason; `on_step(t, y)` runs after the contact
        bookkeeping of every accepted step and may stop with a reason."""

        def guards(t: float, y: np.ndarray) -> np.ndarray:
            g, pen, zmin = self.corner_guards(y)
            return g if extra_guards is None else np.concatenate([g, extra_guards(t, y, pen, zmin)])

        def on_event(t: float, y: np.ndarray, triggered: np.ndarray) -> tuple[str | None, np.ndarray]:
            self.switch_modes(y, triggered)
            if on_extra_event is not None and triggered[N_CORNERS:].any():
                return on_extra_event(t, y, triggered[N_CORNERS:]), y
            return None, y

        def step(t: float, y: np.ndarray) -> str | None:
            self.touch_and_leave(y)
            self.stick_reversed_slips(t, y)
            return on_step(t, y) if on_step is not None else None

        y0 = np.array(y0, dtype=float)
        self.slip_outside_cone(y0)
        return integrate(self.rhs, t0, y0, t_end, self.tol, guards, on_event, step, h0=h0, stats=self.stats,
                         stages=self._stages())
