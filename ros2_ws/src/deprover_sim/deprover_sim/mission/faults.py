"""The fault campaign (`scripts/deprover faults`): a short mission per fault, each judged from
outside as a user would: the exit code and summary.json, the bag (read by `analyze`), the
processes left.

A fault is an action on a running mission (SIGKILL or SIGSTOP a node, SIGKILL the orchestrator)
or a fault injected through a node parameter (a sensor that goes silent, a NaN gyro sample, a
dropped motor command, a hinge that seizes). Every row must pass:
  detected     the mission ended non-zero naming a cause (or, for a fault the onboard software
               tolerates by design, the event that reports it was recorded)
  node_named   summary.json's failed_node is the node at fault (the publisher of a silent or
               dropped topic; the plant for the hinge it simulates); for a tolerated fault: its event came from the node that must
               detect it and the mission still succeeded; None where no summary can exist (the
               orchestrator killed)
  safe         the controller recorded SAFE, safe_by saying who put it there: 'onboard' (its own
               detection) or 'commanded' (the orchestrator's SAFE command) (None where it cannot: the controller itself killed
               or stopped, or the world stopped with it: the plant, the driver that paces the
               plant, the orchestrator; a fault tolerated by design; the recorder's own faults,
               whose bag ends before the SAFE)
  bag_readable `analyze` reads the bag (salvaged if the recorder died)
  data_lost_s  sim time the plant had reached (its last heartbeat, 1 Hz of wall time, so coarse)
               beyond the last recorded message: what the bag misses of the run
  orphans      processes of the mission alive 10 s after the orchestrator ended
"""
from __future__ import annotations

import json
import os
import re
import selectors
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from deprover_control.controller import COMMANDED_SAFE_REASON
from deprover_control.enums import ControllerStateId, EventCode

# the scenario every fault runs in: one hop, 150 s of sim time. Injected faults strike at a tick;
# a process fault (kill, stop) strikes ~2 s of wall time after the goals are queued, so its
# mission ticks at 50 Hz throughout (the multi-rate schedule flies the whole scenario in ~1 s of
# wall time): 7,500 ticks, the strike in the hop's push or flight
WALL_PACED = {'thermal_controller': {'multirate': False}}
SCENARIO = {'name': 'fault', 'hops': 1, 'duration_s': 150.0, 'heartbeat_timeout_s': 3.0,
            'node_overrides': {'plant': {'truth_rate_hz': 10.0, 'clock_every_ticks': 5}}}
NODE_EXECUTABLES = {'plant': 'deprover_sim/plant', 'attitude_estimator': 'deprover_control/attitude_estimator',
                    'thermal_controller': 'deprover_control/thermal_controller',
                    'motor_driver': 'deprover_control/motor_driver', 'bag_recorder': 'deprover_sim/bag_recorder'}
# without these the plant stops ticking (lockstep): the controller has no tick to go SAFE in
STOPS_THE_WORLD = ('plant', 'motor_driver', 'thermal_controller')
ORPHAN_WAIT_S = 10.0


@dataclass(frozen=True)
class Fault:
    name: str
    action: str                    # kill | stop | kill_orchestrator | inject
    node: str | None               # the node acted on / at fault
    overrides: dict = field(default_factory=dict)     # node_overrides of an injected fault
    tolerated: bool = False        # the onboard software rides it out by design (an event, no SAFE)
    event_code: int = -1           # ... the event (EventCode, from the node at fault) recorded then


def _faults() -> list[Fault]:
    rows = [Fault(f'kill {n}', 'kill', n) for n in NODE_EXECUTABLES]
    rows += [Fault(f'stop {n}', 'stop', n) for n in NODE_EXECUTABLES]
    rows += [Fault('kill orchestrator', 'kill_orchestrator', None),
             Fault('stale sensor (/temperature silent)', 'inject', 'plant',
                   {'plant': {'inject_silent_sensor': '/temperature', 'inject_silent_tick': 150}}),
             Fault('NaN sensor (one gyro sample)', 'inject', 'attitude_estimator',
                   {'plant': {'inject_nan_imu_tick': 150}}, tolerated=True, event_code=EventCode.SAMPLE_REJECTED),
             Fault('dropped motor command', 'inject', 'thermal_controller',
                   {'thermal_controller': {'inject_drop_command_tick': 150}}),
             # the hinge seizes before the hop: its push cannot open the lid
             Fault('stalled hinge', 'inject', 'plant', {'plant': {'inject_hinge_stall_tick': 0}})]
    return rows


FAULTS = _faults()
BY_NAME = {f.name.split(' (')[0].replace(' ', '_'): f for f in FAULTS}     # kill_plant, stale_sensor, ...


def _pids(pattern: str) -> list[int]:
    out = subprocess.run(['pgrep', '-f', pattern], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def _of_mission(out: Path, executable: str = '') -> str:
    """pgrep pattern of this mission's processes (every node gets `<out>/params.yaml`)."""
    prefix = f'lib/{re.escape(executable)} .*' if executable else ''
    return prefix + re.escape(f'{out}/params.yaml')


def _signal(pids: list[int], sig: int) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:       # it ended between pgrep and now
            pass


def _read_until(proc: subprocess.Popen, text: str, timeout_s: float) -> bool:
    """True once a line holding `text` is read; False at the end of the output or the timeout."""
    deadline = time.monotonic() + timeout_s
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        while time.monotonic() < deadline:
            if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
                return False
            line = proc.stdout.readline()
            if not line:
                return False
            if text in line:
                return True
    return False


def _scenario(fault: Fault) -> dict:
    doc = json.loads(json.dumps(SCENARIO))
    overrides = {**(WALL_PACED if fault.action != 'inject' else {}), **fault.overrides}
    for node, params in overrides.items():
        doc['node_overrides'].setdefault(node, {}).update(params)
    return {'mission': doc}


def _act(fault: Fault, proc: subprocess.Popen, out: Path) -> None:
    if fault.action == 'kill_orchestrator':
        _signal([proc.pid], signal.SIGKILL)
        return
    if fault.action in ('kill', 'stop'):
        sig = signal.SIGKILL if fault.action == 'kill' else signal.SIGSTOP
        _signal(_pids(_of_mission(out, NODE_EXECUTABLES[fault.node])), sig)


def _analyze(bag: Path) -> dict | None:
    from deprover_sim.mission.analysis import analyze
    from deprover_sim.recording.bag import BagError
    try:
        return analyze(bag)
    except (BagError, OSError):
        return None


def _recorded(bag: Path):
    """The bag's events and controller states (empty if it cannot be read)."""
    from deprover_sim.mission.analysis import Recording, read_bag
    from deprover_sim.recording.bag import BagError
    try:
        return read_bag(bag, ('/events', '/controller/state'))
    except (BagError, OSError):
        return Recording()


def run_fault(fault: Fault, workdir: Path) -> dict:
    """One fault's mission and its row."""
    workdir.mkdir(parents=True, exist_ok=True)
    out = workdir / 'out'
    config = workdir / 'mission.yaml'
    config.write_text(yaml.safe_dump(_scenario(fault)))
    t0 = time.monotonic()
    timed_out = None
    proc = subprocess.Popen([sys.executable, '-m', 'deprover_sim.cli.main', 'mission', '--config', str(config),
                             '--out', str(out)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        started = _read_until(proc, 'goal(s) queued', 120.0)
        if started:
            time.sleep(2.0)
            _act(fault, proc, out)
        timed_out = False
        try:
            rest, _ = proc.communicate(timeout=240)
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(proc.pid, signal.SIGKILL)
            rest, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    deadline = time.monotonic() + ORPHAN_WAIT_S
    while _pids(_of_mission(out)) and time.monotonic() < deadline:
        time.sleep(0.2)
    orphans = len(_pids(_of_mission(out)))
    _signal(_pids(_of_mission(out)), signal.SIGKILL)          # end only what this campaign started
    summary_path = out / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
    bag = out / 'bag'
    if fault.action == 'kill_orchestrator' and not (bag / 'metadata.yaml').exists():
        from deprover_sim.recording.salvage import salvage
        try:
            salvage(bag)
        except Exception:            # noqa: BLE001  (judged below: the bag is unreadable)
            pass
    figures = _analyze(bag)
    recorded = _recorded(bag)
    exit_code = proc.returncode
    failed = summary.get('failed_node') if summary else None
    safe_states = [m for _, m in recorded.states if m.state == ControllerStateId.SAFE]
    went_safe = bool(safe_states)
    # who put it there: the onboard software itself, or the orchestrator's SAFE command
    safe_by = None if not safe_states else (
        'commanded' if all(m.reason == COMMANDED_SAFE_REASON for m in safe_states) else 'onboard')
    if fault.tolerated:
        # the onboard node at fault reports it by code (tools never read event text)
        detected = any(m.code == fault.event_code and m.source == fault.node for _, m in recorded.events)
        node_named = detected and exit_code == 0
    elif fault.action == 'kill_orchestrator':
        # nothing can name it (the campaign killed it): what counts is that nothing outlived it
        detected, node_named = started and exit_code == -signal.SIGKILL and timed_out is False, None
    else:
        detected = started and exit_code not in (0, None) and not timed_out
        node_named = failed == fault.node
    expect_safe = fault.action == 'inject' and not fault.tolerated or (
        fault.action in ('kill', 'stop') and fault.node not in STOPS_THE_WORLD)
    # the bag is the evidence; a dead or hung recorder cannot hold the SAFE that came after it
    safe = went_safe if expect_safe and fault.node != 'bag_recorder' else None
    seen = (summary or {}).get('live_sim_time_s')
    lost = None
    if figures is not None:
        recorded_end = figures['sim_time_s']
        lost = max(0.0, seen - recorded_end) if seen is not None else 0.0
    row = {'fault': fault.name, 'detected': bool(detected), 'node_named': node_named, 'safe': safe,
           'safe_by': safe_by if safe else None,
           'exit_code': exit_code, 'bag_readable': figures is not None, 'data_lost_s': lost, 'orphans': orphans,
           'failed_node': failed, 'end_reason': (summary or {}).get('end_reason'),
           'wall_s': time.monotonic() - t0}
    row['pass'] = bool(row['detected'] and row['node_named'] is not False and row['safe'] is not False
                       and row['bag_readable'] and orphans == 0)
    if not started:
        row['end_reason'] = f'the mission did not start: {rest[-300:]}'
    return row


def campaign(faults: list[Fault], workdir: Path, progress: Callable[[str], None] = print) -> dict:
    """Every fault in turn: {'rows': [...], 'passed': n, 'total': n}."""
    rows = []
    for i, fault in enumerate(faults, 1):
        progress(f'[faults] {i}/{len(faults)} {fault.name} ...')
        row = run_fault(fault, workdir / f'{i:02d}')
        progress(f'[faults]   {"pass" if row["pass"] else "FAIL"}: exit {row["exit_code"]}, named '
                 f'{row["failed_node"]}, {row["wall_s"]:.0f} s ({row["end_reason"]})')
        rows.append(row)
    return {'rows': rows, 'passed': sum(r['pass'] for r in rows), 'total': len(rows)}


def format_table(result: dict) -> str:
    """The campaign's table (README form)."""
    def cell(v) -> str:
        if v is None:
            return '-'
        if isinstance(v, bool):
            return 'yes' if v else 'NO'
        if isinstance(v, float):
            return f'{v:.2f}'
        return str(v)
    head = ('fault', 'detected', 'node named', 'SAFE', 'exit', 'bag readable', 'data lost [s]', 'orphans', 'pass')
    keys = ('fault', 'detected', 'node_named', 'safe', 'exit_code', 'bag_readable', 'data_lost_s', 'orphans', 'pass')
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    def row(r: dict) -> str:
        cells = [cell(r[k]) for k in keys]
        if r.get('safe') and r.get('safe_by'):
            cells[keys.index('safe')] = f"yes ({r['safe_by']})"
        return '| ' + ' | '.join(cells) + ' |'
    lines += [row(r) for r in result['rows']]
    lines.append(f"{result['passed']} of {result['total']} faults pass")
    return '\n'.join(lines)
