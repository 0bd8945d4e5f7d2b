"""Build the four-node graph in one process (for the node-system tests)."""
from __future__ import annotations

from deprover_sim.system.graph import make_node as _make_node


def make_node(harness, name: str, **overrides):
    return harness.add_node(_make_node(harness.context, name, **overrides))


def make_graph(harness, plant=None, estimator=None, controller=None, driver=None) -> dict:
    """All four nodes in the harness's executor, with YAML parameters plus overrides."""
    return {
        'attitude_estimator': make_node(harness, 'attitude_estimator', **(estimator or {})),
        'thermal_controller': make_node(harness, 'thermal_controller', **(controller or {})),
        'motor_driver': make_node(harness, 'motor_driver', **(driver or {})),
        'plant': make_node(harness, 'plant', **(plant or {})),
    }
