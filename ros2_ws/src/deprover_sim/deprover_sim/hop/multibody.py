"""Planar two-body equations of motion: the paper's eq. (6) and a reduced-coordinate cross-check.

Cartesian (DAE) form, eq. (6). Coordinates q = (x_A, z_A, phi_A, x_B, z_B, phi_B) of the two
centres of mass and body angles; the hinge P1 is the constraint
    C(q) = x_A + R(phi_A) s_A - x_B - R(phi_B) s_B = 0            (2 equations)
and the motion follows
    [ M    Phi_q^T ] [ qdd    ]   [ F     ]
    [ Phi_q   0    ] [ lambda ] = [ gamma ]
with M the mass matrix, Phi_q = dC/dq, lambda the hinge reaction (Lagrange multipliers) and the
Baumgarte-stabilised right-hand side
    gamma = -(Phi_q qd)_q qd - 2 alpha Cd - beta^2 C.
We use alpha = beta = 20 1/s (a critically damped constraint error with a 50 ms time
constant): slower than the 91 rad/s contact mode, so it adds no stiffness the integrator must
resolve, yet fast against the hop's 0.1 s .. 10 s motions, so drift from integration error is
pulled back before it grows. M is block diagonal (translations) plus a 2x2 rotation block that
holds the reflected rotor inertia J_r (rotor energy J_r * thetad^2 / 2 with
thetad = omega_B - omega_A), so the system is solved exactly through its Schur complement
(Phi M^-1 Phi^T) lambda = Phi M^-1 F - gamma, a 2x2 solve; `augmented=True` solves the full
8x8 matrix of eq. (6) instead (same answer, used by the tests).

Reduced form: q_r = (x_B, z_B, phi_B, theta) with theta = phi_B - phi_A the hinge angle;
A follows from the hinge. With v = J(q_r) qd_r: (J^T M J) qdd_r = J^T (F - M Jd qd_r).

State vectors (SI):
    DAE      y = [q(6), qd(6), s(8)]             s: tangential contact spring deflections
    reduced  y = [q_r(4), qd_r(4), s(8)]
Corner order: A0..A3 then B0..B3 (bottom-left, bottom-right, top-right, top-left).

The lid cannot close past theta_AB = 0 (it rests on B): a one-sided penalty torque
k_stop (-theta) - c_stop thetad, never pulling, with k_stop = k_g r^2 and c_stop = c_g r^2.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from deprover_sim.hop.contact import ContactMode, GroundContact, corner_force
from deprover_sim.hop.geometry import RoverGeometry
from deprover_sim.hop.motor import TorqueLaw

BAUMGARTE_ALPHA = 20.0   # 1/s
BAUMGARTE_BETA = 20.0    # 1/s
N_CORNERS = 8


def rot(phi: float, v: Sequence[float]) -> tuple[float, float]:
    """R(phi) v: body frame -> world frame in the X-Z plane."""
    c, s = math.cos(phi), math.sin(phi)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


@dataclass
class ContactModes:
    """Discrete contact state per corner: mode and slip direction (+-1)."""

    mode: list[ContactMode]
    slip_dir: list[float]

    @classmethod
    def initial(cls) -> 'ContactModes':
        return cls([ContactMode.FREE] * N_CORNERS, [0.0] * N_CORNERS)

    def copy(self) -> 'ContactModes':
        return ContactModes(list(self.mode), list(self.slip_dir))


class TwoBodyModel:
    """Forces and equations of motion of the rover on a flat ground plane, level or inclined.

    The frame is the ground's: x along it, z along its normal. On a slope of angle alpha
    (`slope_rad`, > 0: the ground descends toward +x) gravity is rotated against the normal:
    g_x = g sin(alpha), g_z = g cos(alpha)."""

    def __init__(self, geometry: RoverGeometry, contact: GroundContact, gravity_mps2: float,
                 reflected_inertia_kgm2: float = 0.0, alpha: float = BAUMGARTE_ALPHA,
                 beta: float = BAUMGARTE_BETA, slope_rad: float = 0.0) -> None:
        self.geometry = geometry
        self.contact = contact
        self.g = gravity_mps2                        # magnitude [m/s^2]
        self.slope_rad = slope_rad
        self.g_x = gravity_mps2 * math.sin(slope_rad)   # along the ground (downhill +x) [m/s^2]
        self.g_z = gravity_mps2 * math.cos(slope_rad)   # into the ground [m/s^2]
        self.jr = reflected_inertia_kgm2
        self.alpha, self.beta = alpha, beta
        g = geometry
        self.ma, self.mb = g.mass_a_kg, g.mass_b_kg
        self.ja, self.jb = g.inertia_a_kgm2, g.inertia_b_kgm2
        self.sa, self.sb = g.hinge_in_a, g.hinge_in_b
        self.corners = [(0, c) for c in g.corners_a()] + [(1, c) for c in g.corners_b()]
        self._corners_a, self._corners_b = tuple(g.corners_a()), tuple(g.corners_b())
        # Closed hinge stop (theta_AB >= 0: A cannot pass through B): the same penalty material
        # as the ground, acting across the lid's width r: k = k_g r^2, c = c_g r^2.
        self.k_stop = contact.stiffness_n_per_m * g.width_m ** 2
        self.c_stop = contact.damping_ns_per_m * g.width_m ** 2
        # inverse of the rotation block [[J_A + J_r, -J_r], [-J_r, J_B + J_r]]
        det = self.ja * self.jb + self.jr * (self.ja + self.jb)
        self.wa, self.wab, self.wb = (self.jb + self.jr) / det, self.jr / det, (self.ja + self.jr) / det

    # ------------------------------------------------------------------------ forces
    def closed_stop_torque(self, theta: float, thd: float) -> float:
        """The closed stop's torque on the hinge: the lid rests on the main body (theta < 0), a
        one-sided penalty that never pulls [N m]."""
        if theta >= 0.0:
            return 0.0
        stop = -self.k_stop * theta - self.c_stop * thd
        return stop if stop > 0.0 else 0.0

    def applied_forces(self, t: float, q: Sequence[float], v: Sequence[float], s: Sequence[float],
                       modes: ContactModes, torque_law: TorqueLaw
                       ) -> tuple[list[float], list[float], float, list[tuple[float, float]]]:
        """Generalised forces F(6), ds/dt(8), hinge torque, per-corner (F_x, F_z) [N, N m]."""
        xa, za, pa, xb, zb, pb = q
        vxa, vza, wa, vxb, vzb, wb = v
        theta, thd = pb - pa, wb - wa
        tau = torque_law(t, theta, thd)
        tin = tau + self.closed_stop_torque(theta, thd)
        f = [self.ma * self.g_x, -self.ma * self.g_z, -tin, self.mb * self.g_x, -self.mb * self.g_z, tin]
        ds = [0.0] * N_CORNERS
        forces = [(0.0, 0.0)] * N_CORNERS
        ca, sa_, cb, sb_ = math.cos(pa), math.sin(pa), math.cos(pb), math.sin(pb)
        for i, (body, (cx, cz)) in enumerate(self.corners):
            if body == 0:
                rx, rz = ca * cx - sa_ * cz, sa_ * cx + ca * cz
                z = za + rz
                if z >= 0.0:
                    continue
                vx, vz = vxa - wa * rz, vza + wa * rx
            else:
                rx, rz = cb * cx - sb_ * cz, sb_ * cx + cb * cz
                z = zb + rz
                if z >= 0.0:
                    continue
                vx, vz = vxb - wb * rz, vzb + wb * rx
            fx, fz, dsi = corner_force(self.contact, z, vx, vz, s[i], modes.mode[i], modes.slip_dir[i])
            ds[i] = dsi
            forces[i] = (fx, fz)
            k = 3 * body
            f[k] += fx
            f[k + 1] += fz
            f[k + 2] += rx * fz - rz * fx
        return f, ds, tau, forces

    # ------------------------------------------------------------------------ DAE, eq. (6)
    def constraint(self, q: Sequence[float]) -> tuple[float, float]:
        """Hinge constraint violation C(q) [m]."""
        ua, ub = rot(q[2], self.sa), rot(q[5], self.sb)
        return (q[0] + ua[0] - q[3] - ub[0], q[1] + ua[1] - q[4] - ub[1])

    def constraint_rate(self, q: Sequence[float], v: Sequence[float]) -> tuple[float, float]:
        """dC/dt [m/s]."""
        ua, ub = rot(q[2], self.sa), rot(q[5], self.sb)
        return (v[0] - v[2] * ua[1] - v[3] + v[5] * ub[1], v[1] + v[2] * ua[0] - v[4] - v[5] * ub[0])

    def _minv(self, f: Sequence[float]) -> list[float]:
        return [f[0] / self.ma, f[1] / self.ma, self.wa * f[2] + self.wab * f[5],
                f[3] / self.mb, f[4] / self.mb, self.wab * f[2] + self.wb * f[5]]

    def dae_accelerations(self, q: Sequence[float], v: Sequence[float], f: Sequence[float],
                          augmented: bool = False) -> tuple[list[float], tuple[float, float]]:
        """Accelerations qdd(6) and multipliers lambda(2) of eq. (6) for forces f."""
        ua, ub = rot(q[2], self.sa), rot(q[5], self.sb)
        phi = ((1.0, 0.0, -ua[1], -1.0, 0.0, ub[1]), (0.0, 1.0, ua[0], 0.0, -1.0, -ub[0]))
        wa2, wb2 = v[2] * v[2], v[5] * v[5]
        c = self.constraint(q)
        cd = self.constraint_rate(q, v)
        gam = (wa2 * ua[0] - wb2 * ub[0] - 2 * self.alpha * cd[0] - self.beta ** 2 * c[0],
               wa2 * ua[1] - wb2 * ub[1] - 2 * self.alpha * cd[1] - self.beta ** 2 * c[1])
        if augmented:
            m = np.zeros((8, 8))
            m[0, 0] = m[1, 1] = self.ma
            m[3, 3] = m[4, 4] = self.mb
            m[2, 2], m[5, 5], m[2, 5], m[5, 2] = self.ja + self.jr, self.jb + self.jr, -self.jr, -self.jr
            m[:6, 6:] = np.array(phi).T
            m[6:, :6] = np.array(phi)
            sol = np.linalg.solve(m, np.concatenate([f, gam]))
            return sol[:6].tolist(), (float(sol[6]), float(sol[7]))
        wphi = [self._minv(row) for row in phi]                      # M^-1 Phi^T, by columns
        a11 = sum(p * w for p, w in zip(phi[0], wphi[0]))
        a12 = sum(p * w for p, w in zip(phi[0], wphi[1]))
        a22 = sum(p * w for p, w in zip(phi[1], wphi[1]))
        wf = self._minv(f)
        b1 = sum(p * w for p, w in zip(phi[0], wf)) - gam[0]
        b2 = sum(p * w for p, w in zip(phi[1], wf)) - gam[1]
        det = a11 * a22 - a12 * a12
        l1, l2 = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
        acc = [wf[k] - wphi[0][k] * l1 - wphi[1][k] * l2 for k in range(6)]
        return acc, (l1, l2)

    def dae_rhs(self, t: float, y: np.ndarray, modes: ContactModes, torque_law: TorqueLaw,
                augmented: bool = False) -> np.ndarray:
        """dy/dt of the DAE state y = [q(6), qd(6), s(8)]."""
        if not augmented:
            return np.array(self.forces_and_rates(t, y, modes, torque_law)[2])
        yl = y.tolist()
        q, v, s = yl[0:6], yl[6:12], yl[12:20]
        f, ds, _, _ = self.applied_forces(t, q, v, s, modes, torque_law)
        acc, _ = self.dae_accelerations(q, v, f, True)
        return np.array(v + acc + ds)

    def _fast_accelerations(self, q: list[float], v: list[float], f: list[float]) -> list[float]:
        """`dae_accelerations` written out by hand (the hot loop: same algebra, no lists)."""
        ca, sa = math.cos(q[2]), math.sin(q[2])
        cb, sb = math.cos(q[5]), math.sin(q[5])
        sax, saz = self.sa
        sbx, sbz = self.sb
        uax, uaz = ca * sax - sa * saz, sa * sax + ca * saz
        ubx, ubz = cb * sbx - sb * sbz, sb * sbx + cb * sbz
        wa, wb = v[2], v[5]
        c0 = q[0] + uax - q[3] - ubx
        c1 = q[1] + uaz - q[4] - ubz
        cd0 = v[0] - wa * uaz - v[3] + wb * ubz
        cd1 = v[1] + wa * uax - v[4] - wb * ubx
        al2, be2 = 2.0 * self.alpha, self.beta * self.beta
        g0 = wa * wa * uax - wb * wb * ubx - al2 * cd0 - be2 * c0
        g1 = wa * wa * uaz - wb * wb * ubz - al2 * cd1 - be2 * c1
        ima, imb = 1.0 / self.ma, 1.0 / self.mb
        w_a, w_ab, w_b = self.wa, self.wab, self.wb
        # rows of Phi: r0 = (1, 0, -uaz, -1, 0, ubz), r1 = (0, 1, uax, 0, -1, -ubx)
        # M^-1 r0 and M^-1 r1 (rotation block couples entries 2 and 5)
        m0_2, m0_5 = -w_a * uaz + w_ab * ubz, -w_ab * uaz + w_b * ubz
        m1_2, m1_5 = w_a * uax - w_ab * ubx, w_ab * uax - w_b * ubx
        a11 = ima + imb - uaz * m0_2 + ubz * m0_5
        a12 = -uaz * m1_2 + ubz * m1_5
        a22 = ima + imb + uax * m1_2 - ubx * m1_5
        wf2, wf5 = w_a * f[2] + w_ab * f[5], w_ab * f[2] + w_b * f[5]
        b1 = f[0] * ima - uaz * wf2 - f[3] * imb + ubz * wf5 - g0
        b2 = f[1] * ima + uax * wf2 - f[4] * imb - ubx * wf5 - g1
        det = a11 * a22 - a12 * a12
        l1 = (a22 * b1 - a12 * b2) / det
        l2 = (a11 * b2 - a12 * b1) / det
        return [(f[0] - l1) * ima, (f[1] - l2) * ima, wf2 - m0_2 * l1 - m1_2 * l2,
                (f[3] + l1) * imb, (f[4] + l2) * imb, wf5 - m0_5 * l1 - m1_5 * l2]

    # ------------------------------------------------------------------------ reduced form
    def full_from_reduced(self, yr: np.ndarray) -> np.ndarray:
        """DAE state from the reduced state (exactly on the constraint manifold)."""
        xb, zb, pb, th, vxb, vzb, wb, thd = yr[:8]
        pa = pb - th
        wa = wb - thd
        ua, ub = rot(pa, self.sa), rot(pb, self.sb)
        xa, za = xb + ub[0] - ua[0], zb + ub[1] - ua[1]
        vxa = vxb - wb * ub[1] + wa * ua[1]
        vza = vzb + wb * ub[0] - wa * ua[0]
        return np.array([xa, za, pa, xb, zb, pb, vxa, vza, wa, vxb, vzb, wb, *yr[8:16]])

    @staticmethod
    def reduced_from_full(y: np.ndarray) -> np.ndarray:
        """Reduced state from a DAE state (B's coordinates, hinge angle and rate)."""
        return np.array([y[3], y[4], y[5], y[5] - y[2], y[9], y[10], y[11], y[11] - y[8], *y[12:20]])

    def reduced_jacobian(self, phi_a: float, phi_b: float) -> np.ndarray:
        """J: body velocities (v_A, omega_A, v_B, omega_B) = J qd_r for q_r = (x_B, z_B, phi_B, theta)."""
        ua, ub = rot(phi_a, self.sa), rot(phi_b, self.sb)
        return np.array([
            [1.0, 0.0, ua[1] - ub[1], -ua[1]],
            [0.0, 1.0, ub[0] - ua[0], ua[0]],
            [0.0, 0.0, 1.0, -1.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0]])

    def mass_matrix(self) -> np.ndarray:
        """M of the Cartesian coordinates, with the reflected rotor inertia on the hinge [SI]."""
        m = np.diag([self.ma, self.ma, self.ja + self.jr, self.mb, self.mb, self.jb + self.jr])
        m[2, 5] = m[5, 2] = -self.jr
        return m

    def reduced_rhs(self, t: float, yr: np.ndarray, modes: ContactModes, torque_law: TorqueLaw) -> np.ndarray:
        """dy/dt of the reduced state y = [q_r(4), qd_r(4), s(8)]."""
        y = self.full_from_reduced(yr)
        q, v, s = y[0:6].tolist(), y[6:12].tolist(), y[12:20].tolist()
        f, ds, _, _ = self.applied_forces(t, q, v, s, modes, torque_law)
        pa, pb = q[2], q[5]
        wa, wb = v[2], v[5]
        ua, ub = rot(pa, self.sa), rot(pb, self.sb)
        jac = self.reduced_jacobian(pa, pb)
        c_acc = np.array([-wb * wb * ub[0] + wa * wa * ua[0], -wb * wb * ub[1] + wa * wa * ua[1], 0, 0, 0, 0])
        m = self.mass_matrix()
        mr = jac.T @ m @ jac
        qdd = np.linalg.solve(mr, jac.T @ (np.array(f) - m @ c_acc))
        return np.concatenate([yr[4:8], qdd, ds])

    def hinge_inertia(self, theta_rad: float) -> float:
        """Effective inertia of the hinge coordinate of the free rover at hinge angle theta:
        1 / (M_r^-1)[theta, theta] with M_r = J^T M J [kg m^2] (independent of the attitude)."""
        jac = self.reduced_jacobian(-theta_rad, 0.0)
        return 1.0 / float(np.linalg.inv(jac.T @ self.mass_matrix() @ jac)[3, 3])

    # ------------------------------------------------------------------------ kinematics
    def corner_kinematics(self, y: Sequence[float]) -> list[tuple[float, float, float, float]]:
        """(x, z, v_x, v_z) of every corner of a DAE state [m, m/s]."""
        out = []
        for body, c in self.corners:
            k = 3 * body
            r = rot(y[k + 2], c)
            w = y[6 + k + 2]
            out.append((y[k] + r[0], y[k + 1] + r[1], y[6 + k] - w * r[1], y[6 + k + 1] + w * r[0]))
        return out

    def corner_heights(self, y: Sequence[float]) -> list[float]:
        """z of every corner [m] (each body's sine and cosine once)."""
        za, sa, ca = float(y[1]), math.sin(y[2]), math.cos(y[2])
        zb, sb, cb = float(y[4]), math.sin(y[5]), math.cos(y[5])
        return ([za + sa * cx + ca * cz for cx, cz in self._corners_a]
                + [zb + sb * cx + cb * cz for cx, cz in self._corners_b])

    def com(self, y: Sequence[float]) -> tuple[float, float, float, float]:
        """System centre of mass (x, z, v_x, v_z) [m, m/s]."""
        m = self.ma + self.mb
        return ((self.ma * y[0] + self.mb * y[3]) / m, (self.ma * y[1] + self.mb * y[4]) / m,
                (self.ma * y[6] + self.mb * y[9]) / m, (self.ma * y[7] + self.mb * y[10]) / m)

    @staticmethod
    def hinge(y: Sequence[float]) -> tuple[float, float]:
        """Hinge angle theta_AB and rate [rad, rad/s]."""
        return y[5] - y[2], y[11] - y[8]

    def momentum(self, y: Sequence[float]) -> tuple[float, float, float]:
        """Linear momentum (p_x, p_z) and angular momentum L about the origin [SI].

        L = J_A omega_A + J_B omega_B + sum(x p_z - z p_x), with the sign of the pitch angle.
        The reflected-rotor term J_r * thetad enters dT/d(omega_A) and dT/d(omega_B) with
        opposite signs, so it cancels: this L is the model's conserved quantity.
        """
        px = self.ma * y[6] + self.mb * y[9]
        pz = self.ma * y[7] + self.mb * y[10]
        lorb = (y[0] * self.ma * y[7] - y[1] * self.ma * y[6]) + (y[3] * self.mb * y[10] - y[4] * self.mb * y[9])
        return px, pz, self.ja * y[8] + self.jb * y[11] + lorb

    def kinetic_energy(self, y: Sequence[float]) -> float:
        """Kinetic energy including the reflected rotor [J]."""
        thd = y[11] - y[8]
        return 0.5 * (self.ma * (y[6] ** 2 + y[7] ** 2) + self.mb * (y[9] ** 2 + y[10] ** 2)
                      + self.ja * y[8] ** 2 + self.jb * y[11] ** 2 + self.jr * thd ** 2)

    def forces_and_rates(self, t: float, y: np.ndarray, modes: ContactModes, torque_law: TorqueLaw
                         ) -> tuple[list[tuple[float, float]], float, list[float]]:
        """`ground_forces` and `dae_rhs` (as a list) of one DAE state from one force evaluation."""
        yl = y.tolist()
        q, v, s = yl[0:6], yl[6:12], yl[12:20]
        f, ds, tau, forces = self.applied_forces(t, q, v, s, modes, torque_law)
        return forces, tau, v + self._fast_accelerations(q, v, f) + ds

    def ground_forces(self, t: float, y: np.ndarray, modes: ContactModes, torque_law: TorqueLaw
                      ) -> tuple[list[tuple[float, float]], float]:
        """Per-corner ground forces and the hinge torque of a DAE state [N, N m]."""
        yl = y.tolist()
        _, _, tau, forces = self.applied_forces(t, yl[0:6], yl[6:12], yl[12:20], modes, torque_law)
        return forces, tau
