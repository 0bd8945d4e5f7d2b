"""The import contracts (.importlinter) hold, and they fail when broken."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / '.importlinter'
SRC = REPO / 'ros2_ws' / 'src'


def _lint(env: dict | None = None) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name('lint-imports')
    return subprocess.run([str(exe), '--config', str(CONFIG), '--no-cache'], capture_output=True, text=True,
                          timeout=120, env=env, cwd=REPO)


def test_import_contracts_are_kept():
    run = _lint()
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert 'Contracts: 4 kept, 0 broken.' in run.stdout


def _copy_packages(tmp: Path) -> Path:
    root = tmp / 'src'
    for pkg in ('deprover_control', 'deprover_sim'):
        shutil.copytree(SRC / pkg / pkg, root / pkg, ignore=shutil.ignore_patterns('__pycache__'))
    return root


def _lint_copy(root: Path) -> subprocess.CompletedProcess:
    return _lint(dict(os.environ, PYTHONPATH=f'{root}{os.pathsep}{os.environ.get("PYTHONPATH", "")}'))


def test_control_importing_the_simulator_breaks_a_contract(tmp_path):
    root = _copy_packages(tmp_path)
    core = root / 'deprover_control' / 'controller.py'
    core.write_text(core.read_text() + '\nfrom deprover_sim.hop import geometry  # noqa: E402,F401\n')
    run = _lint_copy(root)
    assert run.returncode == 1
    assert 'deprover_control (the onboard software) never imports deprover_sim BROKEN' in run.stdout
    assert 'deprover_control.controller -> deprover_sim.hop.geometry' in run.stdout


def test_a_core_importing_a_higher_layer_breaks_the_layers(tmp_path):
    root = _copy_packages(tmp_path)
    core = root / 'deprover_sim' / 'hop' / 'contact.py'
    core.write_text(core.read_text() + '\nfrom deprover_sim.mission import analysis  # noqa: E402,F401\n')
    run = _lint_copy(root)
    assert run.returncode == 1
    assert 'deprover_sim layers' in run.stdout and 'BROKEN' in run.stdout
    assert 'deprover_sim.hop.contact -> deprover_sim.mission.analysis' in run.stdout


def test_a_core_importing_rclpy_breaks_purity(tmp_path):
    root = _copy_packages(tmp_path)
    core = root / 'deprover_control' / 'ticks.py'
    core.write_text(core.read_text() + '\nimport rclpy  # noqa: E402,F401\n')
    run = _lint_copy(root)
    assert run.returncode == 1
    assert 'the cores are pure: no rclpy, no ROS messages BROKEN' in run.stdout
