"""The active and the passive rover side by side (the paper's thermal claim, shown by the nodes).

`make mission` runs its scenario twice, the second time with the passive rover (radiator always
exposed, no law: mission key `passive`); `passive_figures` is what summary.json keeps of the
passive run under `passive`, `compare_plot` the figure: both temperatures against time with
the -30/60 degC limits, the active run's controller state as bands, the hops of both marked.
"""
from __future__ import annotations

from pathlib import Path

from deprover_control.units import NS_PER_S, celsius

PASSIVE_KEYS = ('temperature_min_c', 'temperature_max_c', 'time_above_max_s', 'time_below_min_s',
                'sim_time_s', 'hops_completed', 'distance_travelled_m', 'time_in_state_s', 'exit_code',
                'end_reason', 'bag')


def passive_figures(summary: dict) -> dict:
    """The passive run's temperature figures (the active run's key names) and its outcome."""
    return {k: summary.get(k) for k in PASSIVE_KEYS}


def _policy(bag: Path) -> str:
    """The thermal controller's policy in the run's params.yaml ('paper' if not recorded)."""
    import yaml
    try:
        doc = yaml.safe_load((Path(bag).parent / 'params.yaml').read_text()) or {}
        return str(doc['thermal_controller']['ros__parameters'].get('policy', 'paper'))
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return 'paper'


def compare_plot(active_bag: Path, passive_bag: Path, out_file: Path) -> str:
    """Temperature vs time of both runs, limits, active states shaded, hops marked; the PNG path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from deprover_sim.mission.analysis import STATE_COLORS, _hops, _state_name, read_bag, save_figure, state_spans
    runs = {}
    for name, bag in (('active', active_bag), ('passive', passive_bag)):
        rec = read_bag(Path(bag), topics=('/truth/rover_state', '/controller/state', '/events', '/attitude'))
        truth = [m for _, m in rec.truth]
        t_h = [(m.header.stamp.sec + m.header.stamp.nanosec / NS_PER_S) / 3600.0 for m in truth]
        runs[name] = (rec, t_h, [celsius(m.temperature_k) for m in truth], _hops(rec))
    fig, ax = plt.subplots(figsize=(10, 5.5))
    rec, t_h, temps, hops = runs['active']
    seen = set()
    for t0, t1, st in state_spans(rec, t_h[-1] * 3600.0 if t_h else 0.0):
        label = None if st in seen else f'active: {_state_name(st)}'
        seen.add(st)
        ax.axvspan(t0 / 3600.0, t1 / 3600.0, color=STATE_COLORS.get(st, 'w'), alpha=0.45, lw=0, label=label)
    policy = _policy(active_bag)
    styles = {'active': ('k', f'active rover ({"thermostat" if policy == "thermostat" else "paper law"} in flight '
                              f'+ rest cooling + thermal hops)'),
              'passive': ('tab:red', 'passive rover (radiator always exposed)')}
    for name, (rec, t_h, temps, hops) in runs.items():
        color, label = styles[name]
        ax.plot(t_h, temps, color=color, lw=1.4, label=label)
        for h in hops:
            if h.get('lifted_off'):
                ax.axvline(h['liftoff_time_s'] / 3600.0, color=color, ls=':', lw=1)
                ax.annotate('thermal hop' if h.get('thermal') else 'hop', (h['liftoff_time_s'] / 3600.0, 0.02),
                            xycoords=('data', 'axes fraction'), rotation=90, fontsize=7, color=color)
    rec = runs['active'][0]
    lo, hi = rec.temperature_limits_k()
    ax.axhline(celsius(hi), color='r', ls='--', lw=1, label=f'limits {celsius(lo):.0f} / {celsius(hi):.0f} degC')
    ax.axhline(celsius(lo), color='r', ls='--', lw=1)
    ax.set_xlabel('sim time [h]')
    ax.set_ylabel('temperature [degC]')
    ax.set_title('The same scenario, active and passive rover (node system, lockstep)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc='upper center', bbox_to_anchor=(0.5, -0.14), ncol=3)
    return save_figure(fig, out_file)
