"""Units and conversions shared by every package (SI inside; degrees and degC only at the edges).

Time at every interface is integer nanoseconds (ROS time, bag stamps, timeouts).
"""
from __future__ import annotations

import math

NS_PER_S = 1_000_000_000            # nanoseconds per second
ZERO_C_K = 273.15                   # 0 degC in K
STANDARD_GRAVITY_MPS2 = 9.80665     # g0, the unit of "G" [m/s^2]


def seconds_to_ns(t_s: float) -> int:
    """Seconds -> integer nanoseconds (rounded to the nearest)."""
    return int(round(t_s * NS_PER_S))


def kelvin(temp_c: float) -> float:
    """degC -> K."""
    return temp_c + ZERO_C_K


def celsius(temp_k: float) -> float:
    """K -> degC."""
    return temp_k - ZERO_C_K


def escape_velocity_mps(gravity_mps2: float, body_radius_m: float) -> float:
    """Escape velocity of a homogeneous sphere with this surface gravity: sqrt(2 g R) [m/s]."""
    return math.sqrt(2.0 * gravity_mps2 * body_radius_m)
