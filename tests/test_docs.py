"""Generated documentation is current."""
from __future__ import annotations

import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_parameters_page_is_generated_from_the_config_dataclasses():
    run = subprocess.run([str(REPO / 'scripts/deprover'), 'parameters', '--markdown'], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert (REPO / 'docs' / 'PARAMETERS.md').read_text() == run.stdout, \
        'docs/PARAMETERS.md is stale: scripts/deprover parameters --markdown > docs/PARAMETERS.md'
