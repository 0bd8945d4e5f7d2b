"""Offline analysis of a recorded mission bag (no ROS runtime: rosbags only).

From the recorded topics alone: each hop's lift-off velocity and angle, flight time, distance
and landing state (truth), temperature extremes and time outside the limits, time in each
controller state, events by severity, and the controller-to-motor latency.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from deprover_sim.mission.bag import BagError

STATE_NAMES = {0: 'CLOSED', 1: 'HOP', 2: 'OPEN', 3: 'CLOSE_BEFORE_LANDING', 4: 'SAFE', 5: 'FLIGHT_CLOSED'}
SEVERITY_NAMES = {0: 'DIAGNOSTIC', 1: 'ACTIVITY_LO', 2: 'ACTIVITY_HI', 3: 'WARNING_LO', 4: 'WARNING_HI',
                  5: 'FATAL', 6: 'COMMAND'}
NS = 1_000_000_000
TEMP_MAX_K, TEMP_MIN_K = 333.15, 243.15


def _stamp(msg) -> int:
    return int(msg.header.stamp.sec) * NS + int(msg.header.stamp.nanosec)


@dataclass
class Recording:
    """The parts of a bag the analysis uses, deserialised."""

    truth: list = field(default_factory=list)
    states: list = field(default_factory=list)
    events: list = field(default_factory=list)
    commands: list = field(default_factory=list)
    pwm: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    topics: dict = field(default_factory=dict)


def read_bag(path: Path, topics: tuple[str, ...] | None = None) -> Recording:
    """Read a mission bag; BagError (naming the path and the problem) if it is not one."""
    from rosbags.highlevel import AnyReader
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml; was it closed?)')
    rec = Recording()
    want = {'/truth/rover_state': rec.truth, '/controller/state': rec.states, '/events': rec.events,
            '/deployment_cmd': rec.commands, '/motor/pwm': rec.pwm}
    try:
        with AnyReader([path]) as reader:
            rec.topics = {c.topic: c.msgtype for c in reader.connections}
            rec.counts = Counter()
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, t_ns, raw in reader.messages(connections=conns):
                rec.counts[conn.topic] += 1
                if conn.topic in want:
                    want[conn.topic].append((t_ns, reader.deserialize(raw, conn.msgtype)))
    except BagError:
        raise
    except Exception as err:  # rosbags raises several types for damaged files
        raise BagError(f'{path}: cannot read the bag ({type(err).__name__}: {err})') from err
    rec.counts = dict(rec.counts)
    return rec


def _hops(rec: Recording) -> list[dict]:
    """One entry per HOP state entered: truth lift-off, first touchdown, landing state."""
    truth = [m for _, m in rec.truth]
    starts, prev = [], None
    for _, m in rec.states:
        if m.state == 1 and prev != 1:       # a transition into HOP starts a hop
            starts.append(_stamp(m))
        prev = m.state
    hops = []
    for k, start in enumerate(starts):
        end = starts[k + 1] if k + 1 < len(starts) else math.inf
        seg = [m for m in truth if start <= _stamp(m) < end]
        i_lift = next((i for i, m in enumerate(seg) if m.phase == 1), None)
        if i_lift is None:
            hops.append({'hop': k + 1, 'lifted_off': False})
            continue
        lift = seg[i_lift]
        n0 = lift.hops_completed
        i_td = next((i for i in range(i_lift, len(seg)) if seg[i].hops_completed > n0), None)
        vx, vz = lift.com_vx_mps, lift.com_vz_mps
        hop = {'hop': k + 1, 'lifted_off': True, 'liftoff_time_s': _stamp(lift) / NS,
               'vx_mps': vx, 'vz_mps': vz, 'speed_mps': math.hypot(vx, vz),
               'hop_angle_deg': math.degrees(math.atan2(vx, vz))}
        if i_td is not None:
            td = seg[i_td]
            hop.update({'flight_time_s': (_stamp(td) - _stamp(lift)) / NS,
                        'distance_m': td.com_x_m - lift.com_x_m,
                        'landing_x_m': td.com_x_m,
                        'hinge_at_touchdown_deg': math.degrees(td.hinge_angle_rad),
                        'landed_closed': abs(math.degrees(td.hinge_angle_rad)) < 5.0})
        else:
            hop.update({'flight_time_s': None, 'distance_m': None, 'landed_closed': None})
        hops.append(hop)
    return hops


def _state_times(rec: Recording, t_end_ns: int) -> dict[str, float]:
    out: dict[str, float] = {name: 0.0 for name in STATE_NAMES.values()}
    changes = []
    for _, m in rec.states:
        s = _stamp(m)
        if not changes or changes[-1][1] != m.state:
            changes.append((s, m.state))
    for (t0, st), nxt in zip(changes, changes[1:] + [(t_end_ns, None)]):
        out[STATE_NAMES.get(st, str(st))] += max(0, nxt[0] - t0) / NS
    return out


def _latency(rec: Recording) -> dict:
    cmd_stamps = sorted(_stamp(m) for _, m in rec.commands)
    if not cmd_stamps or not rec.pwm:
        return {'samples': 0, 'mean_s': None, 'max_s': None}
    import bisect
    lags = []
    for _, p in rec.pwm:
        s = _stamp(p)
        i = bisect.bisect_right(cmd_stamps, s) - 1
        if i >= 0:
            lags.append((s - cmd_stamps[i]) / NS)
    if not lags:
        return {'samples': 0, 'mean_s': None, 'max_s': None}
    return {'samples': len(lags), 'mean_s': sum(lags) / len(lags), 'max_s': max(lags),
            'same_tick_fraction': sum(1 for lag in lags if lag == 0.0) / len(lags)}


def analyze(path: Path) -> dict:
    """The mission figures recomputed from a bag."""
    rec = read_bag(path)
    if not rec.truth:
        raise BagError(f'{path}: no /truth/rover_state messages: nothing to analyze')
    truth = [m for _, m in rec.truth]
    t = [_stamp(m) for m in truth]
    temps = [m.temperature_k for m in truth]
    dt = [(b - a) / NS for a, b in zip(t, t[1:])]
    above = sum(d for d, k in zip(dt, temps[1:]) if k > TEMP_MAX_K)
    below = sum(d for d, k in zip(dt, temps[1:]) if k < TEMP_MIN_K)
    hops = _hops(rec)
    done = [h for h in hops if h.get('flight_time_s') is not None]
    severities = Counter(SEVERITY_NAMES.get(m.severity, str(m.severity)) for _, m in rec.events)
    return {
        'sim_time_s': (t[-1] - t[0]) / NS,
        'hops_commanded': len(hops),
        'hops_completed': len(done),
        'distance_travelled_m': truth[-1].com_x_m - truth[0].com_x_m,
        'hops': hops,
        'flight_times_s': [h['flight_time_s'] for h in done],
        'hop_speeds_mps': [h['speed_mps'] for h in hops if h.get('lifted_off')],
        'hop_angles_deg': [h['hop_angle_deg'] for h in hops if h.get('lifted_off')],
        'temperature_min_c': min(temps) - 273.15,
        'temperature_max_c': max(temps) - 273.15,
        'time_above_max_s': above,
        'time_below_min_s': below,
        'time_in_state_s': _state_times(rec, t[-1]),
        'events_by_severity': dict(sorted(severities.items())),
        'controller_to_motor_latency': _latency(rec),
        'message_counts': dict(sorted(rec.counts.items())),
    }


def plot(path: Path, out_dir: Path) -> list[str]:
    """Mission plots from the bag: temperature with state shading, x-z trajectory, attitude and
    hinge, centre-of-mass velocity (Fig. 9 style), ground reaction forces (Fig. 10 style)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rec = read_bag(path, topics=('/truth/rover_state', '/controller/state'))
    truth = [m for _, m in rec.truth]
    t = [_stamp(m) / NS for m in truth]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    colors = {0: '#dddddd', 1: '#ffd27f', 2: '#9fd3ff', 3: '#ffb0b0', 4: '#ff6060', 5: '#c8c8ff'}

    def shade(ax):
        changes = []
        for _, m in rec.states:
            if not changes or changes[-1][1] != m.state:
                changes.append((_stamp(m) / NS, m.state))
        for (t0, st), nxt in zip(changes, changes[1:] + [(t[-1], None)]):
            ax.axvspan(t0, nxt[0], color=colors.get(st, 'w'), alpha=0.5, lw=0)
        for st, c in colors.items():
            ax.plot([], [], color=c, lw=6, label=STATE_NAMES[st])

    def save(fig, name):
        fig.tight_layout()
        p = out_dir / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(str(p))

    fig, ax = plt.subplots(figsize=(9, 4))
    shade(ax)
    ax.plot(t, [m.temperature_k - 273.15 for m in truth], 'k', lw=1.2, label='temperature')
    ax.axhline(60, color='r', ls='--', lw=1)
    ax.axhline(-30, color='b', ls='--', lw=1)
    ax.set_xlabel('sim time [s]')
    ax.set_ylabel('temperature [degC]')
    ax.set_title('Rover temperature, controller state shaded')
    ax.legend(fontsize=7, ncol=4)
    save(fig, 'temperature.png')

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot([m.com_x_m for m in truth], [m.com_z_m for m in truth])
    ax.set_xlabel('x [m]')
    ax.set_ylabel('z [m]')
    ax.set_title('Centre-of-mass trajectory (x-z)')
    ax.grid(alpha=0.3)
    save(fig, 'trajectory_xz.png')

    def series(name: str, ylabel: str, title: str, lines: list[tuple[str, object]]) -> None:
        fig, ax = plt.subplots(figsize=(9, 4))
        for label, fn in lines:
            ax.plot(t, [fn(m) for m in truth], label=label)
        ax.set_xlabel('sim time [s]')
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        save(fig, name)

    series('angles.png', '[deg]', 'Attitude and deployment angle',
           [('theta_R (attitude of B)', lambda m: math.degrees(m.attitude_rad)),
            ('theta_AB (hinge)', lambda m: math.degrees(m.hinge_angle_rad))])
    series('velocity.png', 'centre-of-mass velocity [mm/s]', 'Velocity of the rover (Fig. 9 style)',
           [('v_x', lambda m: m.com_vx_mps * 1e3), ('v_z', lambda m: m.com_vz_mps * 1e3)])
    series('ground_force.png', 'ground reaction [mN]', 'Reaction force from the ground (Fig. 10 style)',
           [('F_x', lambda m: m.ground_fx_n * 1e3), ('F_z', lambda m: m.ground_fz_n * 1e3)])
    return files


def format_summary(s: dict) -> str:
    """The human-readable mission summary."""
    lines = [f"hops completed        {s['hops_completed']} of {s['hops_commanded']} commanded",
             f"distance travelled    {s['distance_travelled_m']:.3f} m in {s['sim_time_s']:.1f} s of sim time"]
    for h in s['hops']:
        if not h.get('lifted_off'):
            lines.append(f"  hop {h['hop']}: no lift-off")
            continue
        ft = '-' if h.get('flight_time_s') is None else f"{h['flight_time_s']:.2f} s"
        dist = '-' if h.get('distance_m') is None else f"{h['distance_m'] * 1e3:.1f} mm"
        closed = {True: 'closed', False: 'OPEN', None: '-'}[h.get('landed_closed')]
        lines.append(f"  hop {h['hop']}: {h['speed_mps'] * 1e3:.2f} mm/s at {h['hop_angle_deg']:.2f} deg, "
                     f"flight {ft}, distance {dist}, landed {closed}")
    lines += [f"temperature           {s['temperature_min_c']:.2f} .. {s['temperature_max_c']:.2f} degC "
              f"(above 60: {s['time_above_max_s']:.0f} s, below -30: {s['time_below_min_s']:.0f} s)",
              'time in state         ' + ', '.join(f'{k} {v:.1f} s' for k, v in s['time_in_state_s'].items() if v > 0),
              'events                ' + ', '.join(f'{k} {v}' for k, v in s['events_by_severity'].items())]
    lat = s['controller_to_motor_latency']
    if lat['samples']:
        lines.append(f"command -> PWM        mean {lat['mean_s'] * 1e3:.2f} ms, max {lat['max_s'] * 1e3:.2f} ms "
                     f"of sim time over {lat['samples']} ticks")
    if 'real_time_factor' in s:
        lines.append(f"real-time factor      {s['real_time_factor']:.2f} ({s['wall_time_s']:.1f} s wall)")
    return '\n'.join(lines)
