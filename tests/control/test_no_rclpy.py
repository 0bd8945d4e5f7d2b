"""The onboard cores are pure: importing every one of them loads neither rclpy nor the
generated message packages (checked in a fresh interpreter, since the full suite imports rclpy)."""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys

import pytest

PURE = ['deprover_control.controller', 'deprover_control.estimator', 'deprover_control.motor_control',
        'deprover_control.ticks', 'deprover_control.thermal_law', 'deprover_control.params', 'deprover_control.rover',
        'deprover_control.events', 'deprover_control.enums', 'deprover_control.units']
FORBIDDEN = ('rclpy', 'deprover_msgs', 'deprover_sim')

PROBE = """
import importlib, json, sys
for name in sys.argv[1:]:
    importlib.import_module(name)
print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {forbidden!r})))
"""


def imported_forbidden(modules: list[str]) -> str:
    code = PROBE.format(forbidden=set(FORBIDDEN))
    done = subprocess.run([sys.executable, '-c', code, *modules], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ))
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_the_pure_control_modules_import_without_rclpy():
    assert imported_forbidden(PURE) == '[]'


def test_the_probe_sees_rclpy_when_it_is_imported():
    # the check is not vacuous: a module that does import rclpy is noticed
    if importlib.util.find_spec('rclpy') is None:    # finds it without importing it here
        pytest.skip('rclpy is not installed')
    assert '"rclpy"' in imported_forbidden(['rclpy'])
