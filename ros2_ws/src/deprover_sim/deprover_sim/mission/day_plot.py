"""The asteroid-day figure: the rover's temperature through the rotations, with the surface
temperature and the sun's elevation of the run's day (from its params.yaml), nights shaded, the
controller's states as bands and the hops marked."""
from __future__ import annotations

import math
from pathlib import Path

from deprover_control.units import NS_PER_S, celsius


def run_day(bag: Path):
    """The run's SurfaceDay (None if the body does not rotate)."""
    from deprover_sim.mission.analysis import plant_world
    return plant_world(bag).day


def day_plot(bag: Path, out_file: Path) -> str:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from deprover_sim.mission.analysis import STATE_COLORS, _hops, _state_name, read_bag, save_figure, state_spans
    day = run_day(bag)
    rec = read_bag(Path(bag), topics=('/truth/rover_state', '/controller/state', '/events', '/attitude'))
    truth = [m for _, m in rec.truth]
    t_s = [(m.header.stamp.sec + m.header.stamp.nanosec / NS_PER_S) for m in truth]
    t_h = [t / 3600.0 for t in t_s]
    fig, (ax, ax_sun) = plt.subplots(2, 1, figsize=(10, 7), sharex=True, gridspec_kw={'height_ratios': [3, 1]})
    seen = set()
    for t0, t1, st in state_spans(rec, t_s[-1]):
        label = None if st in seen else _state_name(st)
        seen.add(st)
        ax.axvspan(t0 / 3600.0, t1 / 3600.0, color=STATE_COLORS.get(st, 'w'), alpha=0.35, lw=0, label=label)
    ax.plot(t_h, [celsius(m.temperature_k) for m in truth], 'k', lw=1.4, label='rover')
    if day is not None:
        n = 600
        grid = [t_s[-1] * k / n for k in range(n + 1)]
        elev = [day.rover.sun_at(t)[0] for t in grid]
        ax.plot([t / 3600.0 for t in grid], [celsius(day.surface_temp_k(e)) for e in elev], color='tab:orange',
                lw=1, ls='-.', label='surface')
        ax_sun.plot([t / 3600.0 for t in grid], [math.degrees(e) for e in elev], color='tab:orange')
        for k in range(n):
            if elev[k] <= 0.0:
                for a in (ax, ax_sun):
                    a.axvspan(grid[k] / 3600.0, grid[k + 1] / 3600.0, color='0.2', alpha=0.12, lw=0)
    for h in _hops(rec):
        if h.get('lifted_off'):
            ax.axvline(h['liftoff_time_s'] / 3600.0, color='k', ls=':', lw=1)
            ax.annotate('thermal hop' if h.get('thermal') else 'hop', (h['liftoff_time_s'] / 3600.0, 0.02),
                        xycoords=('data', 'axes fraction'), rotation=90, fontsize=7)
    lo, hi = rec.temperature_limits_k()
    ax.axhline(celsius(hi), color='r', ls='--', lw=1)
    ax.axhline(celsius(lo), color='r', ls='--', lw=1)
    ax.set_ylabel('temperature [degC]')
    ax.set_title('An asteroid day: the rover through two rotations (nights shaded)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=4, loc='upper center', bbox_to_anchor=(0.5, -0.02))
    ax_sun.axhline(0.0, color='k', lw=0.8)
    ax_sun.set_ylabel('sun elevation [deg]')
    ax_sun.set_xlabel('sim time [h]')
    ax_sun.grid(alpha=0.3)
    return save_figure(fig, out_file)
