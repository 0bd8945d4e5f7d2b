"""Entry point of `scripts/deprover <command>` (also `ros2 run deprover_sim deprover`).

Each sub-command lives in its own module and registers itself through `COMMANDS`; bad input
raises `UsageError`, which is printed as one line naming the field and the valid range, with
exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Sequence

from deprover_sim.errors import SimulationError, UsageError

Register = Callable[[argparse._SubParsersAction], None]
NEGATIVE_NUMBER = re.compile(r'^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$', re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse that reads every negative number as a value (`--torque -1e-3`), not only the
    plain ones it knows (`-1`, `-.5`); the sub-command parsers inherit it."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str):
        """Bad arguments: one line naming the argument and what it allows (exit 2), no usage dump."""
        self.exit(2, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def _integer(key: str | None = None):
    """argparse type: an integer, or an error that says the allowed range of mission key `key`."""
    def parse(text: str) -> int:
        try:
            return int(text)
        except ValueError:
            from deprover_sim.mission.orchestrator import RANGES
            within = f' in {RANGES[key][1]}' if key in RANGES else ''
            raise argparse.ArgumentTypeError(f'{text!r} is not an integer{within}') from None
    parse.__name__ = 'integer'
    return parse


def _register_mission(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('mission', help='run the full mission (orchestrator, bag, summary)')
    p.add_argument('--config', help='mission YAML (default: share/deprover_sim/config/mission.yaml)')
    p.add_argument('--out', help='output folder (default: out/mission-<date>-<time>)')
    p.add_argument('--hops', type=_integer('hops'), help='number of Hop goals (overrides the YAML)')
    p.add_argument('--duration', type=float, help='sim-time limit [s] (overrides the YAML)')
    p.add_argument('--realtime', action='store_true', help='pace the plant to the wall clock')
    p.add_argument('--composed', action='store_true', help='every node in one process on one executor')
    p.add_argument('--target-x', type=float, metavar='M',
                   help='traverse: hop (each when settled) until within 0.1 m of x = M [m]')
    p.add_argument('--max-hops', type=_integer('max_hops'), metavar='N', help='traverse: at most this many hops (20)')
    p.add_argument('--seed', type=_integer('seed'), metavar='S', help="the plant's sensor-noise seed")
    p.add_argument('--foxglove', action='store_true',
                   help='serve a live view over the Foxglove WebSocket protocol (node foxglove_bridge)')
    p.add_argument('--foxglove-port', type=_integer(), metavar='PORT', help="its port (the bridge's default: 8765)")
    p.add_argument('--record-scene', action='store_true',
                   help='also record the drawn rover on /scene, for a bag viewer (MarkerArray)')
    p.set_defaults(func=_mission)
    p = sub.add_parser('analyze', help='recompute the mission figures from a bag (no ROS runtime)')
    p.add_argument('bag')
    p.add_argument('--json', action='store_true')
    p.add_argument('--plots', metavar='DIR', help='write the mission plots here')
    p.set_defaults(func=_analyze)
    p = sub.add_parser('faults', help='the fault campaign: a short mission per fault (kill/stop each node, the '
                                      'orchestrator, sensor and command faults); a table')
    p.add_argument('--only', action='append', metavar='FAULT', help='only this fault (repeatable): '
                   + ', '.join(_fault_names()))
    p.add_argument('--out', help='work folder (default: out/faults-<date>-<time>)')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_faults)
    p = sub.add_parser('recover', help='rebuild a closed bag from one whose recorder died (as ros2 bag reindex)')
    p.add_argument('bag')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_recover)
    p = sub.add_parser('replay', help='re-run a bag\'s sensor data through fresh onboard nodes; report differences')
    p.add_argument('bag')
    p.add_argument('--set', action='append', default=[], metavar='PARAM=VALUE',
                   help='override a thermal_controller parameter, e.g. theta_th1_deg=80 (repeatable)')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_replay)


def _fault_names() -> list[str]:
    from deprover_sim.mission.faults import BY_NAME
    return list(BY_NAME)


def _faults(args: argparse.Namespace) -> int:
    """Exit 0 iff every fault's row passes."""
    import json
    import time
    from pathlib import Path

    from deprover_sim.mission.faults import BY_NAME, FAULTS, campaign, format_table
    for name in args.only or []:
        if name not in BY_NAME:
            raise UsageError(f'--only {name!r} is not a fault (one of: {", ".join(BY_NAME)})')
    chosen = [BY_NAME[n] for n in args.only] if args.only else FAULTS
    work = Path(args.out) if args.out else Path('out') / time.strftime('faults-%Y%m%d-%H%M%S')
    if work.exists() and not work.is_dir():
        raise UsageError(f'--out {work}: is a file, not a folder (choose another)')
    if work.exists() and any(work.iterdir()):
        raise UsageError(f'--out {work}: exists and is not empty (choose another)')
    result = campaign(chosen, work, progress=lambda line: print(line, file=sys.stderr, flush=True))
    (work / 'faults.json').write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2) if args.json else format_table(result))
    return 0 if result['passed'] == result['total'] else 1


def _recover(args: argparse.Namespace) -> int:
    """Salvage every complete chunk of an unclosed bag into a closed one (exit 0), or say that
    the bag is already closed (exit 0); exit 2 if nothing is readable."""
    import json
    from pathlib import Path

    from deprover_sim.recording.bag import BagError
    from deprover_sim.recording.salvage import salvage, scan_bag
    bag = Path(args.bag)
    if not bag.is_dir():
        raise UsageError(f'{bag}: no such bag folder')
    try:
        scan = scan_bag(bag)
        out = {'bag': str(bag), 'size_bytes': scan.size_bytes, 'readable_bytes': scan.readable_bytes,
               'chunks': scan.chunks, 'damage': scan.damage(), 'recovered': False, 'messages': len(scan.messages)}
        if scan.closed and (bag / 'metadata.yaml').exists():
            text = f'{bag}: closed and complete ({len(scan.messages)} messages): nothing to recover'
        else:
            _, n = salvage(bag)
            last = max(t for _, t, _ in scan.messages) / 1e9
            out.update(recovered=True, messages=n, last_message_s=last, kept=str(bag.with_name(bag.name + '.unclosed')))
            text = (f'{bag}: recovered {n} messages (up to t = {last:.3f} s) from {scan.chunks} complete chunks '
                    f'into a closed bag; {scan.size_bytes - scan.readable_bytes:,} bytes were cut; the original is '
                    f'kept as {out["kept"]}')
    except (BagError, OSError) as err:
        raise UsageError(str(err)) from None
    print(json.dumps(out, indent=2) if args.json else text)
    return 0


def _replay(args: argparse.Namespace) -> int:
    """Exit 0 if the replay matches the recording, 1 if it differs."""
    import json
    from pathlib import Path

    import yaml

    from deprover_sim import yaml12
    from deprover_sim.recording.bag import BagError
    from deprover_sim.mission.replay import format_report, replay
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition('=')
        if not sep or not key:
            raise UsageError(f'--set {item!r}: expected PARAM=VALUE')
        try:
            overrides[key.strip()] = yaml12.safe_load(value)      # 1e9 and 1e-3 are numbers
        except yaml.YAMLError:
            overrides[key.strip()] = value
    try:
        report = replay(Path(args.bag), controller_overrides=overrides)
    except BagError as err:
        raise UsageError(str(err)) from None
    except Exception as err:
        if type(err).__name__ in ('ParameterError', 'ParameterNotDeclaredException', 'InvalidParameterTypeException'):
            raise UsageError(f'--set: {err}') from None
        raise
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    return 1 if report['differs'] else 0


def _mission(args: argparse.Namespace) -> int:
    from deprover_sim.mission.orchestrator import run
    return run(args.config, args.out, args.hops, args.duration, args.realtime, args.composed,
               args.target_x, args.max_hops, args.seed, args.foxglove, args.foxglove_port, args.record_scene)


def _analyze(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from deprover_sim.mission.analysis import analyze, format_summary, plot
    from deprover_sim.recording.bag import BagError
    if args.plots:
        try:
            Path(args.plots).mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UsageError(f'--plots {args.plots}: cannot create the folder ({err.strerror})') from None
    try:
        summary = analyze(Path(args.bag))
        if args.plots:
            summary['plots'] = plot(Path(args.bag), Path(args.plots))
    except BagError as err:
        raise UsageError(str(err)) from None
    print(json.dumps(summary, indent=2, default=float) if args.json else format_summary(summary))
    return 0


def _registrars() -> list[Register]:
    from deprover_sim.cli import bench, campaign_cmd, hop_cmds, parameters_cmd, thermal_cmds, traverse_seeds, viz_cmds
    return [hop_cmds.register_hop, hop_cmds.register_sweep, hop_cmds.register_experiment, hop_cmds.register_manoeuvres,
            thermal_cmds.register, bench.register, _register_mission, parameters_cmd.register,
            traverse_seeds.register, campaign_cmd.register, viz_cmds.register]


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser of the `deprover` command line."""
    parser = Parser(
        prog='deprover', description='deprover: asteroid deployment rover simulator, studies and tools')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for register in _registrars():
        register(sub)
    return parser


def _check_plot_path(plot: str | None) -> None:
    """--plot FILE.png: its folder must exist and be writable (before any work is done)."""
    import os
    from pathlib import Path
    if not plot:
        return
    folder = Path(plot).parent
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise UsageError(f'--plot {plot}: the folder {folder} does not exist or is not writable')
    if Path(plot).is_dir():
        raise UsageError(f'--plot {plot}: is a folder (give a file name, e.g. {Path(plot) / "plot.png"})')


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _check_plot_path(getattr(args, 'plot', None))
        return int(args.func(args) or 0)
    except UsageError as err:
        print(f'deprover {args.command}: error: {err}', file=sys.stderr)
        return 2
    except SimulationError as err:
        # an input inside its stated range that the integrator could not take: a named failure
        print(f'deprover {args.command}: the simulation failed: {err} (an input inside its stated range should '
              f'simulate: please report it)', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f'deprover {args.command}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
