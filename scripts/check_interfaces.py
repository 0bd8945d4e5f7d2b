#!/usr/bin/env python3
"""Check every .msg/.srv/.action file of the workspace and name the file and line of an error.

rosidl's own error (during `colcon build`) names the offending text but not its line; this
check runs first in scripts/setup.sh so a broken interface file is reported as
`path:line: message`. Usage: check_interfaces.py <src-dir>; exit 1 on the first broken file.
"""
from __future__ import annotations

import contextlib
import io
import pathlib
import sys

from rosidl_adapter.parser import parse_message_string

SEPARATOR = '---'


def _first_bad_line(package: str, name: str, lines: list[str]) -> tuple[int, str] | None:
    """(1-based line, error) of the first line at which the growing prefix stops parsing."""
    section_start = 0
    for k in range(len(lines)):
        if lines[k].strip() == SEPARATOR:
            section_start = k + 1
            continue
        text = '\n'.join(lines[section_start:k + 1])
        try:
            with contextlib.redirect_stderr(io.StringIO()):  # rosidl prints its own copy
                parse_message_string(package, name, text)
        except Exception as err:  # rosidl raises several types; all mean "invalid here"
            return k + 1, str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return None


def check_file(path: pathlib.Path) -> str | None:
    """An error 'path:line: message', or None if the file parses."""
    package = path.parent.parent.name
    lines = path.read_text(encoding='utf-8').splitlines()
    separators = sum(1 for line in lines if line.strip() == SEPARATOR)
    expected = {'.msg': 0, '.srv': 1, '.action': 2}[path.suffix]
    if separators != expected:
        return f'{path}:1: expected {expected} "---" separator line(s) in a {path.suffix} file, found {separators}'
    bad = _first_bad_line(package, path.stem, lines)
    if bad is not None:
        return f'{path}:{bad[0]}: {bad[1]}'
    return None


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print('usage: check_interfaces.py <src-dir>', file=sys.stderr)
        return 2
    root = pathlib.Path(argv[0])
    errors = []
    for suffix in ('msg', 'srv', 'action'):
        for path in sorted(root.rglob(f'*.{suffix}')):
            err = check_file(path)
            if err:
                errors.append(err)
    for err in errors:
        print(f'interface error: {err}', file=sys.stderr)
    return 1 if errors else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
