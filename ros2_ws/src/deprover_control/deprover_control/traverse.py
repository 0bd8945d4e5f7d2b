"""The next hop of a traverse, from the resting face and the dead-reckoned position (pure).

Which way a manoeuvre moves the rover is fixed by the face it rests on (the model is planar:
no yaw; docs/manoeuvres.md): deploy A (upright, the lid swings) goes +X, toward the hinge;
deploy B (upside down, the main body swings) goes -X, toward the hinge of the turned rover; a
swing off either side goes -X. The distance of deploy A and B follows the paper's speed law,
v = c sqrt(T), and the ballistic range at the hop angle alpha: dx = c^2 T sin(2 alpha) / g.
The planner:
  * at the target (within the tolerance, by the estimate): no hop;
  * a deployment whose smallest hop (min_torque_nm) would end, as expected, further from the
    target than the rover is: hold (the next 0.1-0.3 m is the side swings' or nothing);
  * past the target (on the other side of it from the traverse's start) on a face whose every
    manoeuvre moves away from it: hold, no hop (the swings that would change the face throw the
    rover further, harder each time: a traverse ran away by 10 m that way);
  * the face moves toward the target and has a speed law: the torque for aim_fraction of the
    remaining distance, with the range of the law's flight times a range gain (the bounces and
    the slide after it; a prior, then learnt from the hops flown: RangeCalibration), within
    [min, max] and under the escape speed;
  * a side (no speed law): a side swing at the small reposition torque (toward -X); toward the
    target, one whose expected reach (a prior, then learnt from the swings flown off that face:
    SwingCalibration) would end past the tolerance window is made gentler in proportion to the
    distance left, down to min_swing_torque_nm, and if even that would end further from the
    target than now: hold;
  * the face moves away from the target (or is unknown): a reposition swing at that torque, to
    change the face;
  * a side or reposition swing that left the rover on the same face without gaining
    min_progress_m, or min_progress_fraction of the way, toward the target: the next one from it retry_gain times harder, up to
    max_reposition_torque_nm (a gentle swing off the hinge side rocks the rover back onto it
    for ever; a hard one throws it far -X).
  * aim short (aim_fraction of the way, with the range gain): an overshoot toward -X can only
    be undone upright, which takes face-changing swings that themselves move the rover -X.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from deprover_control.enums import RestingAttitude
from deprover_control.params import DEG, check_fields, spec

MANOEUVRES = ('unknown', 'deploy_A', 'deploy_B', 'side_swing', 'reposition', 'at_target', 'hold')
"""Manoeuvre names; the HOP_STARTED event carries the index (`manoeuvre_code`)."""
CHANGES_FACE = ('side_swing', 'reposition')
"""Manoeuvres flown to change the face (a repeat from the same face is harder: `retry_gain`)."""

FACE_DIRECTION = {RestingAttitude.UPRIGHT: 1.0, RestingAttitude.UPSIDE_DOWN: -1.0,
                  RestingAttitude.HINGE_SIDE: -1.0, RestingAttitude.FAR_SIDE: -1.0, RestingAttitude.UNKNOWN: 0.0}
"""World-x direction every manoeuvre from the face moves the rover in (0: unknown)."""


@dataclass(frozen=True)
class TraverseConfig:
    """Speed laws of the two deployments and the planner's limits."""

    deploy_a_speed_per_sqrt_torque: float = spec(0.724, 'deploy A speed law v = c sqrt(T) (sweep torque)',
                                                 'm/s/sqrt(N m)', lo=0.0, lo_open=True)
    deploy_a_angle_rad: float = spec(3.84, 'deploy A hop angle from the vertical', edge=DEG, lo=0.0, hi=89.0,
                                     lo_open=True)
    deploy_b_speed_per_sqrt_torque: float = spec(1.107, 'deploy B speed law (35.0 mm/s at 1e-3 N m)',
                                                 'm/s/sqrt(N m)', lo=0.0, lo_open=True)
    deploy_b_angle_rad: float = spec(22.4, 'deploy B hop angle from the vertical', edge=DEG, lo=0.0, hi=89.0,
                                     lo_open=True)
    min_torque_nm: float = spec(2e-4, 'smallest traverse hop torque', 'N m', lo=0.0, lo_open=True)
    max_torque_nm: float = spec(5e-3, 'largest traverse hop torque', 'N m', lo=0.0, lo_open=True)
    reposition_torque_nm: float = spec(3e-4, 'torque of a swing that only changes the face', 'N m',
                                       lo=0.0, lo_open=True)
    max_reposition_torque_nm: float = spec(3e-3, 'the hardest face-changing swing (off the hinge side only 3e-3 '
                                           'N m changed the face; from the others it throws the rover metres -X)',
                                           'N m', lo=0.0, lo_open=True)
    min_progress_m: float = spec(0.02, 'a swing that gained less than this toward the target (and left the face) '
                                 'is repeated harder', 'm', lo=0.0)
    min_progress_fraction: float = spec(0.1, '... or less than this fraction of the distance it had to go',
                                        lo=0.0, hi=1.0)
    retry_gain: float = spec(3.0, 'a swing that left the face unchanged: the next one from it this much harder',
                             lo=1.0, hi=10.0)
    deploy_a_range_gain: float = spec(2.5, 'deploy A: prior of its whole displacement (flight and bounces) over '
                                      'the speed law\'s flight range (docs/manoeuvres.md)', lo=0.1, hi=20.0)
    deploy_b_range_gain: float = spec(2.8, 'deploy B: the same prior (the geometric mean of the first deploy B of '
                                      'seeds 11-30, 3.5-3.6e-4 N m: 1.8-3.5; docs/manoeuvres.md)', lo=0.1, hi=20.0)
    range_gain_weight: float = spec(2.0, 'the priors count as this many hops against the hops flown', lo=0.0)
    aim_fraction: float = spec(0.5, 'aim at this fraction of the remaining distance (an overshoot may need a '
                               'change of face to undo)', lo=0.0, hi=1.0, lo_open=True)
    tolerance_m: float = spec(0.1, 'within this of the target: arrived', 'm', lo=0.0, lo_open=True)
    far_side_swing_reach_m: float = spec(0.23, 'a side swing off the far side at reposition_torque_nm: the prior of '
                                         'its displacement (measured 0.228-0.234 m in the -1 m traverses)', 'm',
                                         lo=0.0, lo_open=True)
    hinge_side_swing_reach_m: float = spec(0.02, 'the same off the hinge side (measured 0.022-0.024 m: it creeps)',
                                           'm', lo=0.0, lo_open=True)
    min_swing_torque_nm: float = spec(1.2e-4, 'the gentlest side swing (a swing expected to end past the '
                                      'tolerance window is made gentler, down to this; 1.2e-4 N m still lifted the rover '
                                      'off every face in `deprover manoeuvres`)', 'N m', lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.min_torque_nm > self.max_torque_nm:
            from deprover_control.params import ConfigError
            raise ConfigError(f'min_torque_nm = {self.min_torque_nm:g} is above max_torque_nm = '
                              f'{self.max_torque_nm:g} N m')


@dataclass(frozen=True)
class TraversePlan:
    torque_nm: float             # 0: no hop
    manoeuvre: str               # 'at_target', 'hold', 'deploy_A', 'deploy_B', 'side_swing', 'reposition'
    expected_dx_m: float         # the speed law's flight range times the range gain; a side swing: its
                                 # expected reach (SwingCalibration); NaN for a reposition swing [m]
    reason: str
    law_dx_m: float = math.nan   # the speed law's flight range alone [m]


class RangeCalibration:
    """Each deployment's whole displacement (flight, bounces, slide) over its speed law's flight
    range, learnt from the hops flown: the geometric mean of the measured ratios with the prior
    counted as `range_gain_weight` hops (pure). The bounces make a hop's range several times its
    flight's, and scattered (docs/manoeuvres.md), so one hop moves the estimate only part way."""

    RATIO_LIMITS = (0.2, 10.0)   # a ratio outside these (a hop that went wrong) is clipped

    def __init__(self, cfg: TraverseConfig) -> None:
        self.cfg = cfg
        self.logs: dict[str, list[float]] = {'deploy_A': [], 'deploy_B': []}

    def prior(self, manoeuvre: str) -> float:
        return {'deploy_A': self.cfg.deploy_a_range_gain, 'deploy_B': self.cfg.deploy_b_range_gain}[manoeuvre]

    def gain(self, manoeuvre: str) -> float:
        """The present range gain of deploy_A or deploy_B."""
        w, logs = self.cfg.range_gain_weight, self.logs[manoeuvre]
        if w + len(logs) == 0:
            return self.prior(manoeuvre)
        return math.exp((w * math.log(self.prior(manoeuvre)) + sum(logs)) / (w + len(logs)))

    def update(self, manoeuvre: str, law_dx_m: float, actual_dx_m: float) -> None:
        """A deployment hop ended: its law range and the dead-reckoned displacement [m]."""
        if manoeuvre not in self.logs or not (math.isfinite(law_dx_m) and math.isfinite(actual_dx_m)) or law_dx_m == 0:
            return
        lo, hi = self.RATIO_LIMITS
        self.logs[manoeuvre].append(math.log(min(hi, max(lo, actual_dx_m / law_dx_m))))


class SwingCalibration:
    """Each side's swing displacement per unit torque, learnt from the swings flown off it: the
    geometric mean of |dx| / T with the prior (far_side_swing_reach_m or hinge_side_swing_reach_m
    at reposition_torque_nm) counted as `range_gain_weight` swings (pure). A swing has no speed
    law: its displacement is taken proportional to the torque (the first-order model) and learnt
    only from swings off the same face. Only swings that moved the face's way (-X) count (a harder
    swing off the hinge side can tip the rover +X onto another face: no reach to learn from it)."""

    SIDES = (RestingAttitude.HINGE_SIDE, RestingAttitude.FAR_SIDE)

    def __init__(self, cfg: TraverseConfig) -> None:
        self.cfg = cfg
        self.logs: dict[RestingAttitude, list[float]] = {face: [] for face in self.SIDES}

    def prior_per_nm(self, face: RestingAttitude) -> float:
        """The prior displacement per unit torque of a swing off `face` [m/(N m)]."""
        reach = {RestingAttitude.HINGE_SIDE: self.cfg.hinge_side_swing_reach_m,
                 RestingAttitude.FAR_SIDE: self.cfg.far_side_swing_reach_m}[face]
        return reach / self.cfg.reposition_torque_nm

    def reach_m(self, face: RestingAttitude, torque_nm: float) -> float:
        """The expected displacement magnitude of a swing off `face` at torque_nm [m]."""
        w, logs = self.cfg.range_gain_weight, self.logs[face]
        prior = math.log(self.prior_per_nm(face))
        log_per_nm = prior if w + len(logs) == 0 else (w * prior + sum(logs)) / (w + len(logs))
        return math.exp(log_per_nm) * torque_nm

    def update(self, face: RestingAttitude, manoeuvre: str, torque_nm: float, actual_dx_m: float) -> None:
        """A swing ended: the face it started from, its torque [N m], the dead-reckoned displacement [m]."""
        if (manoeuvre != 'side_swing' or face not in self.logs or not math.isfinite(actual_dx_m)
                or not torque_nm > 0.0 or FACE_DIRECTION[face] * actual_dx_m <= 0.0):
            return
        self.logs[face].append(math.log(abs(actual_dx_m) / torque_nm))


def hop_range_m(speed_per_sqrt_torque: float, angle_rad: float, torque_nm: float, gravity_mps2: float) -> float:
    """Ballistic range of a hop by the speed law: c^2 T sin(2 alpha) / g [m]."""
    return speed_per_sqrt_torque ** 2 * torque_nm * math.sin(2.0 * angle_rad) / gravity_mps2


def plan_hop(cfg: TraverseConfig, face: RestingAttitude, x_m: float, target_x_m: float, gravity_mps2: float,
             max_safe_torque_nm: float, retries: int = 0, gains: RangeCalibration | None = None,
             start_x_m: float = math.nan, swings: SwingCalibration | None = None) -> TraversePlan:
    """The next hop toward target_x_m from x_m, resting on `face` (max_safe_torque_nm: the
    escape-speed guard's limit; retries: swings from this face in a row that left it on this face
    without min_progress_m toward the target, each raising the next swing's torque by retry_gain; gains: the learnt range gains,
    else the priors; start_x_m: where the traverse began, NaN if unknown; swings: the side swings'
    learnt reach, else the priors) [SI]."""
    remaining = target_x_m - x_m
    if abs(remaining) <= cfg.tolerance_m:
        return TraversePlan(0.0, 'at_target', 0.0, f'at the target: x = {x_m:+.3f} m, target {target_x_m:+.3f} m')
    laws = {RestingAttitude.UPRIGHT: ('deploy_A', cfg.deploy_a_speed_per_sqrt_torque, cfg.deploy_a_angle_rad),
            RestingAttitude.UPSIDE_DOWN: ('deploy_B', cfg.deploy_b_speed_per_sqrt_torque, cfg.deploy_b_angle_rad)}
    direction = FACE_DIRECTION[face]
    top = min(cfg.max_torque_nm, max_safe_torque_nm)
    overshot = math.isfinite(start_x_m) and (start_x_m - target_x_m) * (x_m - target_x_m) < 0
    if overshot and face != RestingAttitude.UNKNOWN and direction * remaining < 0:
        return TraversePlan(0.0, 'hold', 0.0, f'hold: past the target (x = {x_m:+.3f} m, target {target_x_m:+.3f} m) '
                                              f'and every manoeuvre from {face.name} moves away from it')
    if face in laws and direction * remaining > 0:
        name, c, angle = laws[face]
        law_per_nm = hop_range_m(c, angle, 1.0, gravity_mps2)
        gain = (gains or RangeCalibration(cfg)).gain(name)
        per_nm = law_per_nm * gain
        torque = max(cfg.min_torque_nm, min(top, cfg.aim_fraction * abs(remaining) / per_nm))
        expected = direction * per_nm * torque
        if abs(remaining - expected) >= abs(remaining):
            return TraversePlan(0.0, 'hold', 0.0, f'hold: the smallest {name} ({torque:.3g} N m, {expected:+.3f} m '
                                                  f'expected) would end further from the target than {remaining:+.3f} m')
        return TraversePlan(torque, name, direction * per_nm * torque,
                            f'{name}: {torque:.3g} N m for {direction * per_nm * torque:+.3f} m of {remaining:+.3f} m '
                            f'(range gain {gain:.2f})', law_dx_m=direction * law_per_nm * torque)
    toward = direction * remaining > 0
    torque = min(cfg.reposition_torque_nm * cfg.retry_gain ** min(retries, 20), cfg.max_reposition_torque_nm, top)
    if face in (RestingAttitude.HINGE_SIDE, RestingAttitude.FAR_SIDE):
        reach = swings or SwingCalibration(cfg)
        if toward and reach.reach_m(face, torque) - abs(remaining) > cfg.tolerance_m:
            # the swing would end past the window: the torque whose expected reach is the remaining
            # distance (the reach taken proportional to the torque), not below the gentlest swing;
            # one that ends inside keeps its torque (the one its reach was measured at)
            torque = min(torque, max(cfg.min_swing_torque_nm, torque * abs(remaining) / reach.reach_m(face, torque)))
        expected = direction * reach.reach_m(face, torque)
        if toward and abs(remaining - expected) >= abs(remaining):
            return TraversePlan(0.0, 'hold', 0.0, f'hold: a side swing off {face.name} ({torque:.3g} N m, '
                                                  f'{expected:+.3f} m expected) would end further from the target '
                                                  f'than {remaining:+.3f} m')
        return TraversePlan(torque, 'side_swing', expected,
                            f'side_swing ({face.name}: moves {"toward" if toward else "away from"} the target, '
                            f'no speed law): {torque:.3g} N m')
    why = 'the face is unknown' if direction == 0 else 'its manoeuvres move away from the target'
    return TraversePlan(torque, 'reposition', math.nan, f'reposition ({face.name}: {why}): {torque:.3g} N m')
