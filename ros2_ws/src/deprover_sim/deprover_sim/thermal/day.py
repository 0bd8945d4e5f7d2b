"""An asteroid day (beyond the paper): the sun and the surface temperature follow local time.

The paper fixes the sun (elevation 60 deg, azimuth 85 deg) and the surface (140 degC). On a
rotating body (`RoverDescription.rotation_period_s` > 0; Ryugu: 7.63 h, Watanabe et al. 2019,
Science 364, 268) the sun follows the local solar time at the site (`RoverDescription.sun_at`:
equinox, +X east), and the surface follows the sun as a parametric day curve with a night floor:

    T_surface = T_night + (T_peak - T_night) * max(0, sin(elevation))^(1/4)

the radiative-equilibrium shape of a low-thermal-inertia surface (the 1/4 power of the
insolation, no lag: Ryugu's thermal inertia is low, about 225-300 SI, and its dayside was seen
near equilibrium by Hayabusa2's TIR, Okada et al. 2020, Nature 579, 518). T_peak is the paper's
140 degC at the subsolar point (the scenario's `ground_temp_c`); the night floor (`surface_night_c`,
default -70 degC) is a parameter, as is the whole curve: a user may give both ends. At night the
sun is below the horizon: no direct sun or albedo on the radiator, the sun sensor sees nothing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from deprover_control.rover import RoverDescription
from deprover_sim.thermal.model import ThermalParams


@dataclass(frozen=True)
class SurfaceDay:
    """The sun and the surface of a rotating body at sim time t."""

    rover: RoverDescription       # the rotation, the site and the start time (shared with the onboard nodes)
    peak_k: float                 # surface temperature under the overhead sun [K]
    night_k: float                # surface temperature with the sun below the horizon [K]

    def surface_temp_k(self, elevation_rad: float) -> float:
        return self.night_k + (self.peak_k - self.night_k) * max(0.0, math.sin(elevation_rad)) ** 0.25

    def thermal_at(self, base: ThermalParams, t_s: float) -> ThermalParams:
        """`base` with the sun and the surface of time t."""
        el, az = self.rover.sun_at(t_s)
        return base.with_(sun_elevation_rad=el, sun_azimuth_rad=az, ground_temp_k=self.surface_temp_k(el))

    def hottest(self, base: ThermalParams) -> ThermalParams:
        """Local noon at the site: the sun highest, the surface hottest (the conditions the
        paper law's thresholds are computed for on a rotating body)."""
        noon_s = ((12.0 - self.rover.local_time_start_h) % 24.0) / 24.0 * self.rover.rotation_period_s
        return self.thermal_at(base, noon_s)
