"""A finished campaign's summary (JSON) and plots (PNG): the speed against the escape speed, the
hop angle, the landing attitude, the distance and each output's sensitivity to each input
(Spearman rank correlation)."""
from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from deprover_control.enums import RestingAttitude
from deprover_sim.campaign.spec import PARAMETERS, CampaignConfig

NUMERIC_OUTPUTS = ('speed_mps', 'hop_angle_deg', 'liftoff_time_s', 'flight_time_s', 'distance_m', 'rest_x_m')
ATTITUDES = tuple(a.name for a in sorted(RestingAttitude, key=lambda a: (a == RestingAttitude.UNKNOWN, a)))


def _column(rows: list[dict], key: str) -> np.ndarray:
    """A numeric column (None: NaN); a categorical input as the index of its choice."""
    p = PARAMETERS.get(key)
    if p is not None and p.categorical:
        return np.array([float(p.choices.index(r[key])) for r in rows])
    return np.array([float(r[key]) if r[key] is not None else math.nan for r in rows], dtype=float)


def _stats(v: np.ndarray) -> dict:
    v = v[np.isfinite(v)]
    if not v.size:
        return {'n': 0}
    p5, p50, p95 = np.percentile(v, [5, 50, 95])
    return {'n': int(v.size), 'mean': float(v.mean()), 'std': float(v.std()), 'min': float(v.min()),
            'p5': float(p5), 'p50': float(p50), 'p95': float(p95), 'max': float(v.max())}


def _varying_inputs(cfg: CampaignConfig) -> list[str]:
    """The inputs that vary (a choice of two or more values counts, as the index of its value)."""
    return [n for n, d in sorted(cfg.parameters.items())
            if d.kind != 'fixed' and not (d.kind == 'choice' and len(d.values) < 2)]


def sensitivity(rows: list[dict], cfg: CampaignConfig) -> dict[str, dict[str, float | None]]:
    """Spearman rank correlation of each numeric output with each varying numeric input (over the
    samples where both are finite); None where it is undefined (a constant column)."""
    from scipy.stats import spearmanr
    out = {}
    for o in NUMERIC_OUTPUTS:
        y = _column(rows, o)
        out[o] = {}
        for i in _varying_inputs(cfg):
            x = _column(rows, i)
            ok = np.isfinite(x) & np.isfinite(y)
            if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
                out[o][i] = None
                continue
            rho = float(spearmanr(x[ok], y[ok]).statistic)
            out[o][i] = rho if math.isfinite(rho) else None
    return out


def summarize(rows: list[dict], cfg: CampaignConfig) -> dict:
    n = len(rows)
    lifted = [r for r in rows if r['lifted_off']]
    landing = Counter(r['landing_attitude'] for r in rows)
    return {
        'name': cfg.name, 'seed': cfg.seed, 'samples': n,
        'parameters': {k: d.as_dict() for k, d in sorted(cfg.parameters.items())},
        'errors': sum(1 for r in rows if r['error']),
        'hopped_fraction': sum(1 for r in rows if r['hopped']) / n if n else None,
        'lifted_off_fraction': len(lifted) / n if n else None,
        'escape_exceeded': sum(1 for r in rows if r['escape_exceeded']),
        'escape_exceeded_fraction': sum(1 for r in rows if r['escape_exceeded']) / n if n else None,
        'landing_attitude_probabilities': {a: landing.get(a, 0) / n for a in ATTITUDES} if n else {},
        'end_reasons': dict(sorted(Counter(r['end_reason'] or 'error' for r in rows).items())),
        **{o: _stats(_column(lifted, o)) for o in NUMERIC_OUTPUTS},
        'escape_speed_mps': _stats(_column(rows, 'escape_speed_mps')),
        'sensitivity_spearman': sensitivity(rows, cfg),
    }


def plot(rows: list[dict], cfg: CampaignConfig, folder: Path) -> list[str]:
    """The campaign's PNG plots in `folder`; their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    folder.mkdir(parents=True, exist_ok=True)
    lifted = [r for r in rows if r['lifted_off']]
    paths = []

    def save(fig, name: str) -> None:
        path = folder / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(str(path))

    speed = _column(lifted, 'speed_mps') * 1e3
    escape = _column(rows, 'escape_speed_mps') * 1e3
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(speed[np.isfinite(speed)], bins=30, color='tab:blue', alpha=0.8, label='lift-off speed')
    over = sum(1 for r in rows if r['escape_exceeded'])
    fin = speed[np.isfinite(speed)]
    if np.isfinite(escape).any():
        lo, hi = float(np.nanmin(escape)), float(np.nanmax(escape))
        top = max(fin.max() if fin.size else 0.0, 1e-9) * 1.15
        if lo <= top:                   # on the axis: the escape speeds' range
            ax.axvspan(lo, min(hi, top), color='tab:red', alpha=0.15, label=f'escape speed {lo:.0f}-{hi:.0f} mm/s')
            ax.set_xlim(0.0, max(top, hi))
        else:                           # far beyond every hop: said, not drawn
            ax.set_xlim(0.0, top)
            ax.text(0.98, 0.95, f'escape speed {lo:.0f}-{hi:.0f} mm/s\n(off the axis)', transform=ax.transAxes,
                    ha='right', va='top', color='tab:red')
    ax.set(xlabel='speed [mm/s]', ylabel='samples', title=f'{cfg.name}: hop speed ({over} of {len(rows)} '
                                                         f'at or above the escape speed)')
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    save(fig, 'speed_hist.png')
    fig, ax = plt.subplots(figsize=(6, 4))
    ang = _column(lifted, 'hop_angle_deg')
    ax.hist(ang[np.isfinite(ang)], bins=30, color='tab:green', alpha=0.8)
    ax.set(xlabel='hop angle from the vertical [deg]', ylabel='samples', title=f'{cfg.name}: hop angle')
    save(fig, 'angle_hist.png')
    fig, ax = plt.subplots(figsize=(6, 4))
    counts = Counter(r['landing_attitude'] for r in rows)
    ax.bar(ATTITUDES, [counts.get(a, 0) / max(len(rows), 1) for a in ATTITUDES], color='tab:purple')
    ax.set(ylabel='probability', title=f'{cfg.name}: resting attitude after the hop')
    ax.tick_params(axis='x', labelsize=8)
    save(fig, 'landing_attitude.png')
    fig, ax = plt.subplots(figsize=(6, 4))
    for key, label in (('distance_m', 'to the first touchdown'), ('rest_x_m', 'to rest')):
        d = np.sort(_column(lifted, key)[np.isfinite(_column(lifted, key))])
        if d.size:
            ax.step(d, np.arange(1, d.size + 1) / d.size, where='post', label=f'{label} ({d.size} samples)')
    ax.set(xlabel='distance toward the hinge side [m]', ylabel='fraction of the samples with that distance',
           title=f'{cfg.name}: distance CDF')
    ax.legend()
    save(fig, 'distance_cdf.png')
    sens = sensitivity(rows, cfg)
    inputs = _varying_inputs(cfg)
    fig, ax = plt.subplots(figsize=(1.2 + 1.0 * max(len(inputs), 1), 3.8))
    m = np.array([[sens[o][i] if sens[o][i] is not None else np.nan for i in inputs] for o in NUMERIC_OUTPUTS])
    if inputs:
        im = ax.imshow(m, cmap='coolwarm', vmin=-1, vmax=1, aspect='auto')
        for (a, b), v in np.ndenumerate(m):
            ax.text(b, a, '-' if not np.isfinite(v) else f'{v:+.2f}', ha='center', va='center', fontsize=8)
        fig.colorbar(im, ax=ax, label='Spearman rho')
    ax.set_xticks(range(len(inputs)), inputs, rotation=30, ha='right', fontsize=8)
    ax.set_yticks(range(len(NUMERIC_OUTPUTS)), NUMERIC_OUTPUTS, fontsize=8)
    ax.set_title(f'{cfg.name}: sensitivity (rank correlation)')
    save(fig, 'sensitivity.png')
    return paths
