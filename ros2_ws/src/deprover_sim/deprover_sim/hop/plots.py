"""PNG plots of the hop studies (matplotlib, no display needed)."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from deprover_control.units import STANDARD_GRAVITY_MPS2  # noqa: E402
from deprover_sim.hop.simulation import HopResult  # noqa: E402


def _save(fig, path: str) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_hop_history(result: HopResult, path: str, title: str = 'Nominal hop') -> None:
    """Centre-of-mass velocity (Fig. 9) and ground reaction force (Fig. 10) against time."""
    h = result.history
    t_end = result.liftoff_time_s * 1.6 if result.hopped else h.t[-1]
    idx = [i for i, t in enumerate(h.t) if t <= t_end]
    t = [h.t[i] for i in idx]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a1.plot(t, [h.com_vx[i] * 1e3 for i in idx], label='v_x (toward hinge)')
    a1.plot(t, [h.com_vz[i] * 1e3 for i in idx], label='v_z')
    a1.set_ylabel('COM velocity [mm/s]')
    a1.set_title(f'{title}: velocity of the centre of mass (Fig. 9)')
    a2.plot(t, [h.ground_fx[i] * 1e3 for i in idx], label='F_x (toward hinge)')
    a2.plot(t, [h.ground_fz[i] * 1e3 for i in idx], label='F_z')
    a2.set_ylabel('ground reaction [mN]')
    a2.set_xlabel('time [s]')
    a2.set_title('reaction force from the ground (Fig. 10)')
    for a in (a1, a2):
        if result.hopped:
            a.axvline(result.liftoff_time_s, color='k', ls=':', lw=1, label='lift-off')
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    _save(fig, path)


def plot_torque_sweep(study: dict, path: str) -> None:
    """Hop speed (Fig. 11) and hop angle (Fig. 12) against torque."""
    pts = [p for p in study['points'] if p['hopped']]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    a1.loglog([p['torque_nm'] for p in pts], [p['speed_mps'] for p in pts], 'o-', label='hop speed')
    a1.axhline(study['escape_velocity_mps'], color='r', ls='--',
               label=f"escape velocity {study['escape_velocity_mps']:.3f} m/s (R = {study['body_radius_m']:g} m)")
    if study['min_hop_torque_nm']:
        a1.axvline(study['min_hop_torque_nm'], color='g', ls=':', label=f"min hop torque {study['min_hop_torque_nm']:.2e} N m")
    if study['escape_torque_nm']:
        a1.axvline(study['escape_torque_nm'], color='r', ls=':', label=f"escape torque {study['escape_torque_nm']:.2e} N m")
    a1.set_ylabel('hop speed [m/s]')
    a1.set_title('Hop velocity for torque variation (Fig. 11)')
    a2.semilogx([p['torque_nm'] for p in pts], [p['hop_angle_deg'] for p in pts], 's-')
    a2.set_ylabel('hop angle from vertical [deg]')
    a2.set_xlabel('constant torque T [N m]')
    a2.set_title('Hop angle for torque variation (Fig. 12)')
    for a in (a1, a2):
        a.grid(alpha=0.3, which='both')
    a1.legend(fontsize=7)
    _save(fig, path)


def plot_shape_sweep(study: dict, key: str, xlabel: str, path: str, figs: str) -> None:
    """Hop speed and hop distance against a shape parameter (Fig. 13-16)."""
    pts = study['points']
    xs = [p[key] for p in pts]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a1.plot(xs, [p['speed_mps'] * 1e3 for p in pts], 'o-')
    a1.set_ylabel('hop speed [mm/s]')
    a2.plot(xs, [(p['distance_m'] if p['distance_m'] is not None else math.nan) for p in pts], 's-',
            label='lift-off to first touchdown (simulated)')
    a2.plot(xs, [(p['ballistic_range_m'] if p['ballistic_range_m'] is not None else math.nan) for p in pts], '^--',
            label='ballistic range v_x 2 v_z / g')
    a2.set_ylabel('hop distance [m]')
    a2.legend(fontsize=7)
    a2.set_xlabel(xlabel)
    a1.set_title(f'Hop velocity and distance against {xlabel} ({figs})')
    for a in (a1, a2):
        a.grid(alpha=0.3)
    _save(fig, path)


def plot_experiments(study: dict, path: str) -> None:
    """Travel distance against time, simulation (each motor model) and experiment (Fig. 19-21)."""
    exps = study['experiments']
    fig, axes = plt.subplots(1, len(exps), figsize=(5 * len(exps), 4), squeeze=False)
    for ax, e in zip(axes[0], exps):
        for name, m in e['models'].items():
            ax.plot(m['travel_t_s'], [d * 1e3 for d in m['travel_distance_m']], label=f'sim: {name}')
        meas = e['measured']
        g = study['gravity_g'] * STANDARD_GRAVITY_MPS2
        ts = [i * study['duration_s'] / 100 for i in range(101)]
        ax.plot(ts, [math.hypot(meas['vhx_mps'] * t, meas['vhz_mps'] * t - 0.5 * g * t * t) * 1e3 for t in ts],
                'k--', label='experiment: ballistic from Table 5 v_h')
        ax.set_title(f"Experiment {e['experiment']}: deploy {e['deploy']}, {e['angle_command_deg']:g} deg")
        ax.set_xlabel('time [s]')
        ax.set_ylabel('travel distance [mm]')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)
