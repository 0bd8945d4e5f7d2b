"""Every closed set is one IntEnum, and each equals the constants of its interface file."""
from __future__ import annotations

import re
from enum import IntEnum
from pathlib import Path

import pytest

from deprover_control.enums import (ControllerStateId, EventCode, HopMode, HopStart, MotorMode, Opcode, Phase,
                                    RestingAttitude, Severity, Status)

MSGS = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'src' / 'deprover_msgs'
CONSTANT = re.compile(r'^\s*u?int\d+\s+([A-Z][A-Z0-9_]*)\s*=\s*(\d+)', re.M)


def constants(relpath: str, section: int = 0, prefix: str = '', root: Path = MSGS) -> dict[str, int]:
    """NAME -> value of the constants in one section (split at ---) of an interface file whose
    names start with `prefix` (stripped)."""
    text = re.split(r'^---\s*$', (root / relpath).read_text(), flags=re.M)[section]
    return {name[len(prefix):]: int(value) for name, value in CONSTANT.findall(text) if name.startswith(prefix)}


CASES = [
    (ControllerStateId, 'msg/ControllerState.msg', 0, ''),
    (Severity, 'msg/Event.msg', 0, '', ),
    (EventCode, 'msg/Event.msg', 0, 'CODE_'),
    (Opcode, 'srv/Command.srv', 0, ''),
    (Status, 'srv/Command.srv', 1, ''),
    (MotorMode, 'msg/DeploymentCommand.msg', 0, 'MODE_'),
    (HopMode, 'action/Hop.action', 0, 'MODE_'),
    (HopStart, 'action/Hop.action', 0, 'START_'),
    (Phase, 'msg/AttitudeEstimate.msg', 0, 'PHASE_'),
    (RestingAttitude, 'msg/AttitudeEstimate.msg', 0, 'RESTING_'),
    (Phase, 'msg/RoverState.msg', 0, 'PHASE_'),
]


@pytest.mark.parametrize('enum, path, section, prefix', CASES, ids=[f'{c[0].__name__}-{c[1]}' for c in CASES])
def test_enum_equals_the_interface_constants(enum: type[IntEnum], path: str, section: int, prefix: str):
    found = constants(path, section, prefix)
    if enum is Severity:       # Event.msg holds the severities and the CODE_ constants
        found = {k: v for k, v in found.items() if not k.startswith('CODE_')}
    assert found == {m.name: m.value for m in enum}, f'{enum.__name__} differs from {path}'


def test_the_parser_sees_a_changed_constant(tmp_path):
    # the check is not vacuous: a renumbered constant in a copy of the file is noticed
    (tmp_path / 'msg').mkdir()
    text = (MSGS / 'msg/ControllerState.msg').read_text().replace('uint8 SAFE=4', 'uint8 SAFE=7')
    (tmp_path / 'msg' / 'ControllerState.msg').write_text(text)
    assert constants('msg/ControllerState.msg', root=tmp_path)['SAFE'] == 7 != ControllerStateId.SAFE
