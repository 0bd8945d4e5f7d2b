"""Entry point of `scripts/deprover <command>` (also `ros2 run deprover_sim deprover`).

Each sub-command lives in its own module and registers itself through `COMMANDS`; bad input
raises `UsageError`, which is printed as one line naming the field and the valid range, with
exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from deprover_sim.errors import UsageError

Register = Callable[[argparse._SubParsersAction], None]


def _register_mission(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('mission', help='run the full mission (orchestrator, bag, summary)')
    p.add_argument('--config')
    p.add_argument('--out')
    p.add_argument('--hops', type=int)
    p.add_argument('--duration', type=float)
    p.add_argument('--realtime', action='store_true')
    p.set_defaults(func=_mission_not_implemented)


def _mission_not_implemented(args: argparse.Namespace) -> int:
    print('deprover mission: not implemented yet (the orchestrator lands with the mission '
          'issue); nothing was run.', file=sys.stderr)
    return 3


def _registrars() -> list[Register]:
    from deprover_sim.cli import bench, hop_cmds, thermal_cmds
    return [hop_cmds.register_hop, hop_cmds.register_sweep, hop_cmds.register_experiment,
            thermal_cmds.register, bench.register, _register_mission]


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser of the `deprover` command line."""
    parser = argparse.ArgumentParser(
        prog='deprover', description='deprover: asteroid deployment rover simulator, studies and tools')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for register in _registrars():
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UsageError as err:
        print(f'deprover {args.command}: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'deprover {args.command}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
