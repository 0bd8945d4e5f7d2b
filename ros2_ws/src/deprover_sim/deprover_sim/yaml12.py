"""YAML as people write numbers: PyYAML follows YAML 1.1, which reads `1e6` or `1e-3` (no dot)
as a string; YAML 1.2 and ROS 2's own parameter files read them as floats. `safe_load` is
yaml.safe_load with the YAML 1.2 float forms added."""
from __future__ import annotations

import re

import yaml

class Loader(yaml.SafeLoader):
    """SafeLoader whose implicit floats are YAML 1.2's (integers stay integers)."""


Loader.add_implicit_resolver('tag:yaml.org,2002:float', re.compile(
    r'^[-+]?(\.[0-9]+|[0-9]+\.[0-9]*([eE][-+]?[0-9]+)?|[0-9]+[eE][-+]?[0-9]+)$'), list('-+0123456789.'))


def safe_load(text: str):
    """yaml.safe_load, reading 1e6 and 1e-3 as floats."""
    return yaml.load(text, Loader=Loader)   # noqa: S506  (a SafeLoader subclass)
