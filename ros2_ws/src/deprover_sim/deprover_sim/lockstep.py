"""The plant's start gate (pure): the first tick waits until the graph can hear it.

Lockstep starts with the plant's first tick; a message published before its subscribers have
matched is lost, and with it the determinism of the run and the completeness of the bag. The
gate opens once every topic the plant publishes has the subscriptions the ICD lists
(`deprover_sim.icd`) plus `extra` more per topic (1: the bag recorder), the motor driver's
/motor/pwm publisher is there, and `delay_ns` of wall time have passed since the plant started
(time for the recorder to match the onboard nodes' own topics, which the plant cannot see),
and, for a mission, the orchestrator has said /mission/start (its hop goals are queued).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from deprover_control.units import NS_PER_S
from deprover_sim import icd

NOT_GATED = ('/events', '/diagnostics', '/mission/start')   # every node's, or the orchestrator's


def required_subscriptions(extra: int) -> dict[str, int]:
    """topic -> subscriptions needed before the first tick, for the plant's topics."""
    return {t.name: len(t.subscribers) + extra for t in icd.published_by(icd.PLANT) if t.name not in NOT_GATED}


@dataclass(frozen=True)
class StartGate:
    required: Mapping[str, int]          # topic -> subscriptions
    pwm_publishers: int = 1
    delay_ns: int = 0
    go_required: bool = False            # wait for the orchestrator's /mission/start too

    @classmethod
    def for_graph(cls, extra_subscribers: int, delay_ns: int, go_required: bool = False) -> 'StartGate':
        return cls(required_subscriptions(extra_subscribers), 1, delay_ns, go_required)

    def missing(self, subscriptions: Mapping[str, int], pwm_publishers: int, waited_ns: int,
                go: bool = False) -> list[str]:
        """What the gate still waits for (empty: open)."""
        out = [f'{topic}: {subscriptions.get(topic, 0)} of {n} subscriptions'
               for topic, n in self.required.items() if subscriptions.get(topic, 0) < n]
        if pwm_publishers < self.pwm_publishers:
            out.append(f'/motor/pwm: {pwm_publishers} of {self.pwm_publishers} publishers')
        if waited_ns < self.delay_ns:
            out.append(f'start delay: {waited_ns / NS_PER_S:.2f} of {self.delay_ns / NS_PER_S:.2f} s')
        if self.go_required and not go:
            out.append('/mission/start: not yet')
        return out
