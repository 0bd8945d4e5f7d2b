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

from deprover_control.controller import ControllerConfig
from deprover_control.enums import ControllerStateId, EventCode, Phase, RestingAttitude, Severity
from deprover_control.resting import MANOEUVRE_BY_FACE, nearest_face
from deprover_control.traverse import MANOEUVRES
from deprover_control.units import NS_PER_S, celsius
from deprover_sim.recording.bag import BagError
from deprover_sim.recording.reader import read_bag as _read

ANALYSED = ('/truth/rover_state', '/controller/state', '/events', '/deployment_cmd', '/motor/pwm', '/attitude')


def _stamp(msg) -> int:
    return int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)


@dataclass
class Recording:
    """The parts of a bag the analysis uses, deserialised: (receive stamp, message) pairs."""

    truth: list = field(default_factory=list)
    states: list = field(default_factory=list)
    events: list = field(default_factory=list)
    commands: list = field(default_factory=list)
    pwm: list = field(default_factory=list)
    attitude: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    topics: dict = field(default_factory=dict)
    damage: str | None = None                  # what a damaged bag lost (None: intact)

    def temperature_limits_k(self) -> tuple[float, float]:
        """(min, max) allowable temperature: what the controller reported, else its defaults."""
        if self.states:
            m = self.states[0][1]
            return m.temp_min_k, m.temp_max_k
        cfg = ControllerConfig()
        return cfg.temp_min_k, cfg.temp_max_k


def read_bag(path: Path, topics: tuple[str, ...] | None = None) -> Recording:
    """Read a mission bag (`topics`: only these; None: every topic, counted); BagError (naming
    the path and the problem) if it is not one."""
    wanted = ANALYSED if topics is None else tuple(t for t in ANALYSED if t in topics)
    got = _read(Path(path), wanted, count_only=topics)
    m = got.messages
    return Recording(truth=m.get('/truth/rover_state', []), states=m.get('/controller/state', []),
                     events=m.get('/events', []), commands=m.get('/deployment_cmd', []), pwm=m.get('/motor/pwm', []),
                     attitude=m.get('/attitude', []), counts=got.counts, topics=got.topics, damage=got.damage)


def _state_name(state: int) -> str:
    return ControllerStateId(state).name if state in tuple(ControllerStateId) else str(state)


def _severity_name(severity: int) -> str:
    return Severity(severity).name if severity in tuple(Severity) else str(severity)


def _hop_starts(rec: Recording) -> list[int]:
    """Stamps [ns] at which the controller entered HOP (each starts a hop)."""
    starts, prev = [], None
    for _, m in rec.states:
        if m.state == ControllerStateId.HOP and prev != ControllerStateId.HOP:
            starts.append(_stamp(m))
        prev = m.state
    return starts


def _run_values(bag: Path) -> dict:
    """The plant's parameters of the run, from <out>/params.yaml beside the bag (the run's
    record); {} if there is none or it is damaged."""
    import yaml
    params = Path(bag).parent / 'params.yaml'
    if params.is_file():
        try:
            doc = yaml.safe_load(params.read_text()) or {}
            return dict((doc.get('plant') or {}).get('ros__parameters') or {})
        except yaml.YAMLError:
            return {}
    return {}


def _run_config(cls, values: dict):
    from deprover_control.params import from_values, parameter_names
    try:
        return from_values(cls, {k: v for k, v in values.items() if k in parameter_names(cls)})
    except Exception:       # noqa: BLE001  (a damaged record: the defaults)
        return cls()


def run_rover(bag: Path):
    """The run's RoverDescription (dimensions, sun), else the defaults."""
    from deprover_control.rover import RoverDescription
    return _run_config(RoverDescription, _run_values(bag))


def plant_world(bag: Path):
    """The run's world (plant_core.PlantConfig: rover, thermal design, environment, day) from
    <out>/params.yaml beside the bag (the run's record), else the defaults."""
    from deprover_control.motor_control import MotorModel
    from deprover_control.rover import RoverDescription
    from deprover_sim.plant_core import PlantParams
    values = _run_values(bag)
    return _run_config(PlantParams, values).plant_config(_run_config(RoverDescription, values),
                                                         _run_config(MotorModel, values))


def thermal_consistency_k(rec: Recording, params, day=None) -> float | None:
    """Largest difference between the recorded temperature and the standalone thermal model fed
    the recorded attitude and exposure (thermal.history.replay_recorded) [K]; `day`: the
    environment follows the asteroid day."""
    from deprover_sim.thermal.history import replay_recorded
    truth = [m for _, m in rec.truth]
    if len(truth) < 2:
        return None
    t = [_stamp(m) / NS_PER_S for m in truth]
    env = None if day is None else (lambda t_s: day.thermal_at(params, t_s))
    model = replay_recorded(params, t, [m.attitude_rad for m in truth], [m.radiator_exposure for m in truth],
                            truth[0].temperature_k, environment=env)
    return float(max(abs(a - m.temperature_k) for a, m in zip(model, truth)))


def _hops(rec: Recording, thermal: tuple[float, float] | None = None) -> list[dict]:
    """One entry per HOP state entered: truth lift-off, first touchdown, landing state; with
    thermal = (C, Q_R) also the heat the radiator shed in the flight (Q_R t - C dT) [J]."""
    truth = [m for _, m in rec.truth]
    starts = _hop_starts(rec)
    hops = []
    for k, start in enumerate(starts):
        end = starts[k + 1] if k + 1 < len(starts) else math.inf
        seg = [m for m in truth if start <= _stamp(m) < end]
        before = _resting_before(rec, truth, start)
        i_lift = next((i for i, m in enumerate(seg) if m.phase == Phase.IN_FLIGHT), None)
        if i_lift is None:
            hops.append({'hop': k + 1, 'lifted_off': False, **before})
            continue
        lift = seg[i_lift]
        n0 = lift.hops_completed
        i_td = next((i for i in range(i_lift, len(seg)) if seg[i].hops_completed > n0), None)
        vx, vz = lift.com_vx_mps, lift.com_vz_mps
        hop = {'hop': k + 1, **before, 'lifted_off': True, 'liftoff_time_s': _stamp(lift) / NS_PER_S,
               'vx_mps': vx, 'vz_mps': vz, 'speed_mps': math.hypot(vx, vz),
               'hop_angle_deg': math.degrees(math.atan2(vx, vz))}
        if i_td is not None:
            td = seg[i_td]
            hop.update({'flight_time_s': (_stamp(td) - _stamp(lift)) / NS_PER_S,
                        'distance_m': td.com_x_m - lift.com_x_m,
                        'landing_x_m': td.com_x_m,
                        'hinge_at_touchdown_deg': math.degrees(td.hinge_angle_rad),
                        'landed_closed': abs(td.hinge_angle_rad) <= ControllerConfig().closed_tolerance_rad,
                        'flight_temperature_change_k': td.temperature_k - lift.temperature_k})
            if thermal is not None:
                c_j_per_k, q_r_w = thermal
                hop['heat_shed_j'] = q_r_w * hop['flight_time_s'] - c_j_per_k * hop['flight_temperature_change_k']
        else:
            hop.update({'flight_time_s': None, 'distance_m': None, 'landed_closed': None})
        hops.append(hop)
    return hops


def _resting_before(rec: Recording, truth: list, start_ns: int) -> dict:
    """How the rover rested when the hop started: the estimator's class and confidence (the
    last estimate at or before the start), the manoeuvre that face makes of the hop, and the
    face from the truth (to check the estimate)."""
    est = None
    for _, m in rec.attitude:
        if _stamp(m) > start_ns:
            break
        est = m
    code = getattr(est, 'resting_attitude', 0)          # bags recorded before the field: UNKNOWN
    cls = RestingAttitude(code) if code in tuple(RestingAttitude) else RestingAttitude.UNKNOWN
    last = None
    for m in truth:
        if _stamp(m) > start_ns:
            break
        last = m
    true_face = nearest_face(last.body_b.pitch_rad).name if last is not None else None
    manoeuvre, thermal = MANOEUVRE_BY_FACE[cls], False
    for _, e in rec.events:                   # the controller's own word on it (a traverse plans it)
        if e.code == EventCode.HOP_STARTED and e.source == 'thermal_controller' and _stamp(e) == start_ns:
            values = dict(zip(e.value_names, e.values))
            code = values.get('manoeuvre_code')
            if code is not None and 0 <= int(code) < len(MANOEUVRES):
                manoeuvre = MANOEUVRES[int(code)]
            thermal = bool(values.get('thermal', 0.0))
    return {'resting_attitude_before': cls.name,
            'resting_confidence_before': float(getattr(est, 'resting_confidence', 0.0)),
            'resting_attitude_truth': true_face, 'manoeuvre': manoeuvre, 'thermal': thermal}


def traverse_figures(path: Path, summary: dict, target_x_m: float, tolerance_m: float) -> dict:
    """A traverse's figures from the bag's truth: where it ended, whether it got within
    tolerance of the target, and per hop `useful`, the distance gained toward the target from
    the hop's start to the next hop's start (or the end) [m]; adds them to summary['hops']."""
    rec = read_bag(path, ('/truth/rover_state', '/controller/state'))
    truth = [m for _, m in rec.truth]
    starts = _hop_starts(rec)

    def x_at(t_ns: float) -> float:
        last = truth[0]
        for m in truth:
            if _stamp(m) > t_ns:
                break
            last = m
        return last.com_x_m
    final_x = truth[-1].com_x_m
    marks = [x_at(t) for t in starts] + [final_x]
    for hop, x0, x1 in zip(summary.get('hops', []), marks, marks[1:]):
        hop['useful'] = abs(x0 - target_x_m) - abs(x1 - target_x_m)
    return {'target_x_m': target_x_m, 'final_x_m': final_x,
            'reached_target': abs(final_x - target_x_m) <= tolerance_m}


def traverse_plot(path: Path, out_file: Path, target_x_m: float, tolerance_m: float) -> str:
    """x against time for a traverse: the truth and the onboard dead reckoning, the target band,
    each hop's start marked with its manoeuvre and the face it started from (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rec = read_bag(path, ('/truth/rover_state', '/controller/state', '/attitude', '/events'))
    truth = [m for _, m in rec.truth]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.axhspan(target_x_m - tolerance_m, target_x_m + tolerance_m, color='#c8f0c8', label='target +- tolerance')
    ax.plot([_stamp(m) / NS_PER_S for m in truth], [m.com_x_m for m in truth], 'k', lw=1.3, label='truth x')
    est = [m for _, m in rec.attitude]
    ax.plot([_stamp(m) / NS_PER_S for m in est], [getattr(m, 'position_x_m', math.nan) for m in est], 'C0--',
            lw=1, label='onboard dead reckoning')
    starts = _hop_starts(rec)
    for k, start in enumerate(starts):
        before = _resting_before(rec, truth, start)
        ax.axvline(start / NS_PER_S, color='C1', lw=0.8)
        ax.annotate(f"{k + 1} {before['manoeuvre']}\n({before['resting_attitude_before'].lower()})",
                    (start / NS_PER_S, 0.97 - 0.09 * (k % 4)), xycoords=('data', 'axes fraction'), fontsize=6,
                    va='top', ha='left', color='C1')
    if starts and truth:        # the hops, and 10 min after the last (the run may rest for hours more)
        ax.set_xlim(0.0, min(_stamp(truth[-1]) / NS_PER_S, starts[-1] / NS_PER_S + 600.0))
    ax.set_xlabel('sim time [s]')
    ax.set_ylabel('centre-of-mass x [m]')
    ax.set_title(f'Traverse to x = {target_x_m:g} m: hops (manoeuvre, resting face before)')
    ax.legend(fontsize=7, loc='lower left')
    ax.grid(alpha=0.3)
    return save_figure(fig, out_file)


def save_figure(fig, out_file: Path) -> str:
    """Lay out, write (folders made) and close a figure; its path."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    out_file = Path(out_file)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_file, dpi=110)
    plt.close(fig)
    return str(out_file)


def _state_times(rec: Recording, t_end_ns: int) -> dict[str, float]:
    out: dict[str, float] = {s.name: 0.0 for s in ControllerStateId}
    changes = []
    for _, m in rec.states:
        s = _stamp(m)
        if not changes or changes[-1][1] != m.state:
            changes.append((s, m.state))
    for (t0, st), nxt in zip(changes, changes[1:] + [(t_end_ns, None)]):
        out[_state_name(st)] += max(0, nxt[0] - t0) / NS_PER_S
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
            lags.append((s - cmd_stamps[i]) / NS_PER_S)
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
    dt = [(b - a) / NS_PER_S for a, b in zip(t, t[1:])]
    temp_min_k, temp_max_k = rec.temperature_limits_k()
    above = sum(d for d, k in zip(dt, temps[1:]) if k > temp_max_k)
    below = sum(d for d, k in zip(dt, temps[1:]) if k < temp_min_k)
    world = plant_world(path)
    thermal = world.thermal
    hops = _hops(rec, (thermal.heat_capacity_j_per_k, thermal.internal_heat_w))
    done = [h for h in hops if h.get('flight_time_s') is not None]
    severities = Counter(_severity_name(m.severity) for _, m in rec.events)
    accepted = sum(1 for _, e in rec.events if e.code == EventCode.HOP_GOAL_ACCEPTED and e.source == 'thermal_controller')
    return {
        'sim_time_s': (t[-1] - t[0]) / NS_PER_S,
        # the controller's own (thermal) hops are not commanded; a goal accepted but never started
        # (the mission ended first) is; a traverse goal commands each of its hops (so with a
        # traverse and a goal never started as well, a lower bound: the events name no goal)
        'hops_commanded': max(sum(1 for h in hops if not h.get('thermal')), accepted),
        'hop_goals_accepted': accepted,
        'hops_completed': len(done),
        'distance_travelled_m': truth[-1].com_x_m - truth[0].com_x_m,
        'hops': hops,
        'landings_open': sum(1 for h in hops if h.get('landed_closed') is False),
        'thermal_hops': sum(1 for h in hops if h.get('thermal')),
        'heat_shed_per_flight_j': [h['heat_shed_j'] for h in done if 'heat_shed_j' in h],
        'flight_times_s': [h['flight_time_s'] for h in done],
        'hop_speeds_mps': [h['speed_mps'] for h in hops if h.get('lifted_off')],
        'hop_angles_deg': [h['hop_angle_deg'] for h in hops if h.get('lifted_off')],
        'temperature_min_c': celsius(min(temps)),
        'temperature_max_c': celsius(max(temps)),
        'time_above_max_s': above,
        'time_below_min_s': below,
        'temperature_limits_c': [celsius(temp_min_k), celsius(temp_max_k)],    # the controller's (its state)
        'thermal_model_max_diff_k': thermal_consistency_k(rec, thermal, world.day),
        'time_in_state_s': _state_times(rec, t[-1]),
        'events_by_severity': dict(sorted(severities.items())),
        'controller_to_motor_latency': _latency(rec),
        'message_counts': dict(sorted(rec.counts.items())),
        'bag_damage': rec.damage,
    }


S_ = ControllerStateId
STATE_COLORS = {S_.CLOSED: '#dddddd', S_.HOP: '#ffd27f', S_.OPEN: '#9fd3ff', S_.CLOSE_BEFORE_LANDING: '#ffb0b0',
                S_.SAFE: '#ff6060', S_.FLIGHT_CLOSED: '#c8c8ff', S_.REST_OPEN: '#a8e6a1'}


def state_spans(rec: Recording, t_end_s: float) -> list[tuple[float, float, int]]:
    """(start [s], end [s], state) of each controller state in turn."""
    changes = []
    for _, m in rec.states:
        if not changes or changes[-1][1] != m.state:
            changes.append((_stamp(m) / NS_PER_S, m.state))
    return [(t0, nxt[0], st) for (t0, st), nxt in zip(changes, changes[1:] + [(t_end_s, None)])]


def plot(path: Path, out_dir: Path) -> list[str]:
    """Mission plots from the bag: temperature with state shading, x-z trajectory, attitude and
    hinge, centre-of-mass velocity (Fig. 9 style), ground reaction forces (Fig. 10 style)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rec = read_bag(path, topics=('/truth/rover_state', '/controller/state'))
    truth = [m for _, m in rec.truth]
    t = [_stamp(m) / NS_PER_S for m in truth]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    s = ControllerStateId
    colors = STATE_COLORS

    def shade(ax):
        for t0, t1, st in state_spans(rec, t[-1]):
            ax.axvspan(t0, t1, color=colors.get(st, 'w'), alpha=0.5, lw=0)
        for st, c in colors.items():
            ax.plot([], [], color=c, lw=6, label=_state_name(st))

    def save(fig, name):
        fig.tight_layout()
        p = out_dir / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(str(p))

    fig, ax = plt.subplots(figsize=(9, 4))
    shade(ax)
    ax.plot(t, [celsius(m.temperature_k) for m in truth], 'k', lw=1.2, label='temperature')
    t_lo, t_hi = rec.temperature_limits_k()
    ax.axhline(celsius(t_hi), color='r', ls='--', lw=1)
    ax.axhline(celsius(t_lo), color='b', ls='--', lw=1)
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
    thermal = s.get('thermal_hops', 0)
    lines = [f"bag damaged           {s['bag_damage']}; figures from what was read"] if s.get('bag_damage') else []
    if s.get('bag_salvaged_messages') is not None:
        lines.append(f"bag salvaged          {s['bag_salvaged_messages']} messages of the unclosed bag's flushed chunks "
                     f"(the recorder died); figures from them")
    thermal_done = sum(1 for h in s['hops'] if h.get('thermal') and h.get('flight_time_s') is not None)
    finished = s.get('hop_goals_finished')          # (the orchestrator's: goals the controller ended)
    unsettled = (f" (landed; {finished} of {s['hops_commanded']} settled, the controller's end of a hop, "
                 f"before the sim-time limit)" if finished is not None and 'target_x_m' not in s
                 and finished < s['hops_completed'] - thermal_done else '')
    lines += [f"hops completed        {s['hops_completed'] - thermal_done} of {s['hops_commanded']} commanded"
              + (f" + {thermal_done} of {thermal} thermal" if thermal else '') + unsettled,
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
    lo, hi = s.get('temperature_limits_c', (-30.0, 60.0))      # (summaries written before the key: Table 1's)
    lines += [f"temperature           {s['temperature_min_c']:.2f} .. {s['temperature_max_c']:.2f} degC "
              f"(above {hi:g}: {s['time_above_max_s']:.0f} s, below {lo:g}: {s['time_below_min_s']:.0f} s)",
              'time in state         ' + ', '.join(f'{k} {v:.1f} s' for k, v in s['time_in_state_s'].items() if v > 0),
              f"thermal hops          {s.get('thermal_hops', 0)}, net heat shed per flight (Q_R t - C dT; "
              f"< 0: absorbed) " + (', '.join(f'{q:.0f}' for q in s.get('heat_shed_per_flight_j', [])) or '-') + ' J',
              'events                ' + ', '.join(f'{k} {v}' for k, v in s['events_by_severity'].items())]
    p = s.get('passive')
    if p:
        lines.append(f"passive rover         {p['temperature_min_c']:.2f} .. {p['temperature_max_c']:.2f} degC "
                     f"(above {hi:g}: {p['time_above_max_s']:.0f} s, below {lo:g}: {p['time_below_min_s']:.0f} s), "
                     f"same scenario")
    lat = s['controller_to_motor_latency']
    if lat['samples']:
        lines.append(f"command -> PWM        mean {lat['mean_s'] * 1e3:.2f} ms, max {lat['max_s'] * 1e3:.2f} ms "
                     f"of sim time over {lat['samples']} ticks")
    if 'real_time_factor' in s:
        lines.append(f"real-time factor      {s['real_time_factor']:.2f} ({s['wall_time_s']:.1f} s wall)")
    return '\n'.join(lines)
