"""pytest fixtures shared by the suite."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture
def ros():
    """A private ROS world per test (own Context, executor, domain id; ordered teardown).
    Imported here, not at the top: tests/control runs without rclpy."""
    from ros_harness import RosHarness
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()

