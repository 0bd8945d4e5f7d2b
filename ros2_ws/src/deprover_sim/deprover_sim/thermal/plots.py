"""PNG plots of the thermal studies (Fig. 5-6 style)."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from deprover_control.units import ZERO_C_K  # noqa: E402


def _limits(ax, t_min_c: float, t_max_c: float) -> None:
    ax.axhspan(t_min_c, t_max_c, color='g', alpha=0.07, label=f'operating range {t_min_c:g}..{t_max_c:g} degC')
    ax.axhline(t_max_c, color='r', ls='--', lw=1)
    ax.axhline(t_min_c, color='b', ls='--', lw=1)


def _save(fig, path: str) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_histories(t_s: np.ndarray, temps_c: list[np.ndarray], labels: list[str], title: str,
                   t_min_c: float, t_max_c: float, path: str) -> None:
    """Temperature against time for one or several runs, with the operating range."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    step = max(1, len(t_s) // 4000)
    for temp, label in zip(temps_c, labels):
        ax.plot(t_s[::step] / 3600.0, temp[::step], lw=1.2, label=label)
    _limits(ax, t_min_c, t_max_c)
    ax.set_xlabel('time [h]')
    ax.set_ylabel('rover temperature [degC]')
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    _save(fig, path)


def plot_map(le: np.ndarray, qr: np.ndarray, maps: dict, t_min_c: float, t_max_c: float, path: str) -> None:
    """Max and min temperature over the (L_E, Q_R) grid for each model, region in range."""
    models = [m for m in ('passive', 'deployment', 'thermostat') if m in maps]
    fig, axes = plt.subplots(len(models), 2, figsize=(10, 4 * len(models)), sharex=True, sharey=True, squeeze=False)
    for row, model in enumerate(models):
        for col, key in enumerate(('t_max_c', 't_min_c')):
            ax = axes[row][col]
            z = np.asarray(maps[model][key])
            im = ax.pcolormesh(qr, le, z, shading='nearest', cmap='coolwarm')
            fig.colorbar(im, ax=ax, label=f'{key[:5]} [degC]')
            ok = (np.asarray(maps[model]['t_max_c']) <= t_max_c) & (np.asarray(maps[model]['t_min_c']) >= t_min_c)
            if ok.any() and not ok.all():
                ax.contour(qr, le, ok.astype(float), levels=[0.5], colors='k', linewidths=1.5)
            for i, l in enumerate(le):
                for j, q in enumerate(qr):
                    if ok[i, j]:
                        ax.plot(q, l, 'k.', ms=4)
            ax.set_title(f'{model}: {"maximum" if key == "t_max_c" else "minimum"} temperature')
            ax.set_xlabel('internal heat Q_R [W]')
            ax.set_ylabel('radiator side L_E [m]')
    fig.suptitle(f'dots: within {t_min_c:g}..{t_max_c:g} degC for the whole run')
    _save(fig, path)


def plot_thresholds(theta_deg: np.ndarray, t_eq_c: np.ndarray, th1_deg: float, th2_deg: float,
                    t_max_c: float, path: str) -> None:
    """Open equilibrium temperature against attitude, with the thresholds."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(theta_deg, t_eq_c, label='equilibrium temperature, radiator open')
    ax.axhline(t_max_c, color='r', ls='--', lw=1, label=f'allowable maximum {t_max_c:g} degC')
    for th, name in ((th1_deg, 'theta_Th1'), (th2_deg, 'theta_Th2')):
        if th is not None and math.isfinite(th):
            ax.axvline(th, color='k', ls=':', lw=1)
            ax.annotate(f'{name} = {th:.1f} deg', (th, t_max_c), textcoords='offset points', xytext=(4, 6), fontsize=8)
    ax.axvspan(th1_deg, th2_deg, color='orange', alpha=0.1, label='closed (eq. 1)')
    ax.set_xlabel('attitude theta_R [deg] (0: radiator facing space, 180: facing the surface)')
    ax.set_ylabel('temperature [degC]')
    ax.set_xlim(0, 360)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)
