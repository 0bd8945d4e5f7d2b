"""The hop's hot path compiled with numba (cached on disk): the DAE right-hand side with the
contact forces and the torque law, the corner guards, and the six stages of a Dormand-Prince
step with its error norm. The same algebra as `multibody.TwoBodyModel.applied_forces`,
`_fast_accelerations`, `dynamics.ContactDynamics.corner_guards` and `integrator.integrate`
(tests/test_compiled_core.py holds them together); used when the torque law has a `spec`
(`motor.LawSpec`) and the formulation is the DAE.

The model's numbers travel as one float array P (see `model_params`), the corners as body
index and body-frame offsets, the contact state as int (mode) and float (slip direction)
arrays, the torque law as (kind, parameters).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from deprover_sim.hop import motor

# torque law kinds, as literals: numba bakes globals into its cache, which only this file's
# changes invalidate, so motor's numbering is checked against them here
CONST, PD, SERVO_MOTOR, DC_DUTY, JAM = 0, 1, 2, 3, 4
if (CONST, PD, SERVO_MOTOR, DC_DUTY, JAM) != (motor.LAW_CONST, motor.LAW_PD, motor.LAW_SERVO_MOTOR,
                                              motor.LAW_DC_DUTY, motor.LAW_JAM):
    raise ImportError('hop.compiled: the torque law kinds differ from hop.motor LAW_* (update both)')

# P indices
MA, MB, WA, WAB, WB, SAX, SAZ, SBX, SBZ, GX, GZ, ALPHA, BETA, KSTOP, CSTOP, K, C, MU, MUD = range(19)
SLIP = 2                          # ContactMode.SLIP


def model_params(model) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(P, corner body, corner x, corner z) of a TwoBodyModel."""
    ct = model.contact
    p = np.array([model.ma, model.mb, model.wa, model.wab, model.wb, model.sa[0], model.sa[1], model.sb[0],
                  model.sb[1], model.g_x, model.g_z, model.alpha, model.beta, model.k_stop, model.c_stop,
                  ct.stiffness_n_per_m, ct.damping_ns_per_m, ct.mu_static, ct.mu_dynamic], dtype=np.float64)
    body = np.array([b for b, _ in model.corners], dtype=np.int64)
    cx = np.array([c[0] for _, c in model.corners], dtype=np.float64)
    cz = np.array([c[1] for _, c in model.corners], dtype=np.float64)
    return p, body, cx, cz


@njit(cache=True)
def law_torque(kind: int, lp: np.ndarray, theta: float, thd: float) -> float:
    if kind == CONST:
        return lp[0]
    if kind == PD:
        tau = lp[1] * (lp[0] - theta) - lp[2] * thd
        return min(lp[3], max(-lp[3], tau))
    if kind == JAM:
        return -lp[0] * (theta - lp[2]) - lp[1] * thd
    if kind == SERVO_MOTOR:      # target, kp, kd, then the motor as DC_DUTY's lp[1:]
        duty = min(1.0, max(-1.0, lp[1] * (lp[0] - theta) - lp[2] * thd))
        off = 2
    elif kind == DC_DUTY:        # duty, kt, N, V, R, eta, back_emf
        duty = lp[0]
        off = 0
    else:
        return math.nan          # (LawSpec refuses other kinds)
    duty = min(1.0, max(-1.0, duty))
    kt, n, v, r, eta = lp[off + 1], lp[off + 2], lp[off + 3], lp[off + 4], lp[off + 5]
    emf = kt * n * thd if lp[off + 6] != 0.0 else 0.0
    return eta * n * kt * ((duty * v - emf) / r)


@njit(cache=True)
def dae_rhs(y: np.ndarray, mode: np.ndarray, slip_dir: np.ndarray, p: np.ndarray, body: np.ndarray,
            cx: np.ndarray, cz: np.ndarray, kind: int, lp: np.ndarray) -> np.ndarray:
    """dy/dt of y = [q(6), qd(6), s(8)]."""
    xa, za, pa, xb, zb, pb = y[0], y[1], y[2], y[3], y[4], y[5]
    vxa, vza, wa, vxb, vzb, wb = y[6], y[7], y[8], y[9], y[10], y[11]
    theta, thd = pb - pa, wb - wa
    tin = law_torque(kind, lp, theta, thd)
    if theta < 0.0:
        stop = -p[KSTOP] * theta - p[CSTOP] * thd
        if stop > 0.0:
            tin += stop
    f = np.empty(6)
    f[0], f[1], f[2] = p[MA] * p[GX], -p[MA] * p[GZ], -tin
    f[3], f[4], f[5] = p[MB] * p[GX], -p[MB] * p[GZ], tin
    out = np.zeros(20)
    ca, sa_, cb, sb_ = math.cos(pa), math.sin(pa), math.cos(pb), math.sin(pb)
    k, c = p[K], p[C]
    for i in range(8):
        if body[i] == 0:
            rx, rz = ca * cx[i] - sa_ * cz[i], sa_ * cx[i] + ca * cz[i]
            z = za + rz
            if z >= 0.0:
                continue
            vx, vz = vxa - wa * rz, vza + wa * rx
        else:
            rx, rz = cb * cx[i] - sb_ * cz[i], sb_ * cx[i] + cb * cz[i]
            z = zb + rz
            if z >= 0.0:
                continue
            vx, vz = vxb - wb * rz, vzb + wb * rx
        fz = k * (-z) - c * vz
        if fz < 0.0:
            fz = 0.0
        if mode[i] == SLIP:
            fx = -slip_dir[i] * p[MUD] * fz
        else:
            fx = -(k * y[12 + i] + c * vx)
            out[12 + i] = vx
        j = 3 * body[i]
        f[j] += fx
        f[j + 1] += fz
        f[j + 2] += rx * fz - rz * fx
    # accelerations: `TwoBodyModel._fast_accelerations`
    ca, sa = math.cos(pa), math.sin(pa)
    cb, sb = math.cos(pb), math.sin(pb)
    uax, uaz = ca * p[SAX] - sa * p[SAZ], sa * p[SAX] + ca * p[SAZ]
    ubx, ubz = cb * p[SBX] - sb * p[SBZ], sb * p[SBX] + cb * p[SBZ]
    c0 = xa + uax - xb - ubx
    c1 = za + uaz - zb - ubz
    cd0 = vxa - wa * uaz - vxb + wb * ubz
    cd1 = vza + wa * uax - vzb - wb * ubx
    al2, be2 = 2.0 * p[ALPHA], p[BETA] * p[BETA]
    g0 = wa * wa * uax - wb * wb * ubx - al2 * cd0 - be2 * c0
    g1 = wa * wa * uaz - wb * wb * ubz - al2 * cd1 - be2 * c1
    ima, imb = 1.0 / p[MA], 1.0 / p[MB]
    w_a, w_ab, w_b = p[WA], p[WAB], p[WB]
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
    out[0:6] = y[6:12]
    out[6], out[7], out[8] = (f[0] - l1) * ima, (f[1] - l2) * ima, wf2 - m0_2 * l1 - m1_2 * l2
    out[9], out[10], out[11] = (f[3] + l1) * imb, (f[4] + l2) * imb, wf5 - m0_5 * l1 - m1_5 * l2
    return out


@njit(cache=True)
def dp_step(t: float, y: np.ndarray, h: float, k1: np.ndarray, a: np.ndarray, e: np.ndarray, atol: np.ndarray,
            rtol: float, mode: np.ndarray, slip_dir: np.ndarray, p: np.ndarray, body: np.ndarray, cx: np.ndarray,
            cz: np.ndarray, kind: int, lp: np.ndarray):
    """One Dormand-Prince 5(4) attempt: (y_new, k7, RMS error norm). `a`: the 7x7 tableau."""
    n = y.size
    ks = np.empty((7, n))
    ks[0] = k1
    yi = y.copy()
    for i in range(1, 7):
        for m in range(n):
            acc = 0.0
            for j in range(i):
                acc += a[i, j] * ks[j, m]
            yi[m] = y[m] + h * acc
        ks[i] = dae_rhs(yi, mode, slip_dir, p, body, cx, cz, kind, lp)
    en2 = 0.0
    for m in range(n):
        err = 0.0
        for j in range(7):
            err += e[j] * ks[j, m]
        err *= h
        scale = atol[m] + rtol * max(abs(y[m]), abs(yi[m]))
        en2 += (err / scale) ** 2
    return yi, ks[6].copy(), math.sqrt(en2 / n)


@njit(cache=True)
def corner_guards(y: np.ndarray, mode: np.ndarray, slip_dir: np.ndarray, p: np.ndarray, body: np.ndarray,
                  cx: np.ndarray, cz: np.ndarray):
    """`ContactDynamics.corner_guards`: (guards(8), deepest penetration, lowest corner)."""
    g = np.ones(8)
    pen = -1.0
    zmin = math.inf
    k, c = p[K], p[C]
    for i in range(8):
        j = 3 * body[i]
        ph = y[j + 2]
        cs, sn = math.cos(ph), math.sin(ph)
        rx, rz = cs * cx[i] - sn * cz[i], sn * cx[i] + cs * cz[i]
        z = y[j + 1] + rz
        vx = y[6 + j] - y[8 + j] * rz
        vz = y[7 + j] + y[8 + j] * rx
        zmin = min(zmin, z)
        if z < 0.0:
            pen = max(pen, -z)
            if mode[i] == SLIP:
                g[i] = vx * slip_dir[i]
            else:
                fz = max(0.0, k * (-z) - c * vz)
                g[i] = p[MU] * fz - abs(k * y[12 + i] + c * vx)
    return g, max(pen, -zmin), zmin
