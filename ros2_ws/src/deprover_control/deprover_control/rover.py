"""What the world and the onboard software must agree on, declared once: the rover's shape and
mass (Table 2, uniform density), the body it sits on, the sun, and the sensor timing.

The plant, the attitude estimator and the thermal controller each declare these same
parameters from `RoverDescription`; the orchestrator sets them for all three at once (mission
YAML key `rover`), so they cannot disagree. The motor data sheet is shared the same way
(`motor_control.MotorModel`, declared by the plant and the motor driver).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from deprover_control.params import DEG, GEES, check_fields, spec
from deprover_control.units import NS_PER_S, escape_velocity_mps


def wrap_pi(a: float) -> float:
    """Angle wrapped to (-pi, pi] [rad]."""
    return -((-a + math.pi) % (2.0 * math.pi) - math.pi)


def rotate(phi: float, v: tuple[float, float]) -> tuple[float, float]:
    """The X-Z vector v turned by the pitch phi (body frame -> world frame) [rad, any unit]."""
    c, s = math.cos(phi), math.sin(phi)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def hinge_offsets(width_m: float, height_a_m: float, height_b_m: float
                  ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Body-frame offsets of the hinge P1 from each centre of mass: s_A = (r/2, -h_A/2) and
    s_B = (r/2, +h_B/2) (the hinge is on the top +X edge of B, the bottom +X edge of A) [m]."""
    return (0.5 * width_m, -0.5 * height_a_m), (0.5 * width_m, 0.5 * height_b_m)


@dataclass(frozen=True)
class RoverDescription:
    """Table 2 rover (uniform density) on a small body, sun direction of Table 1 [SI]."""

    mass_kg: float = spec(1.2, 'total mass M of the rover', 'kg', lo=0.0, lo_open=True)
    width_m: float = spec(0.12, 'width r of both bodies (square footprint r x r)', 'm', lo=0.0, lo_open=True)
    height_m: float = spec(0.12, 'total height h of the closed rover', 'm', lo=0.0, lo_open=True)
    ratio_h: float = spec(0.2, 'deployment ratio: height of A / total height', lo=0.0, hi=1.0,
                          lo_open=True, hi_open=True)
    gravity_mps2: float = spec(1e-4, 'surface gravity of the small body', edge=GEES, lo=0.0, lo_open=True)
    body_radius_m: float = spec(50.0, 'radius of the small body (escape speed sqrt(2 g R))', 'm',
                                lo=0.0, lo_open=True)
    deploy: str = spec('A', 'initial configuration: A (B on the ground, the lid swings) or B (reversed)',
                       choices=('A', 'B'))
    sun_elevation_rad: float = spec(60.0, 'sun elevation above the horizon (Table 1 lambda)', edge=DEG,
                                    lo=-90.0, hi=90.0)
    sun_azimuth_rad: float = spec(85.0, 'sun azimuth from +X toward +Y (Table 1 psi)', edge=DEG)
    # an asteroid day (beyond the paper): with a rotation period the sun follows local solar
    # time at the site (equinox, +X east, +Y north); 0 keeps the paper's fixed sun above
    rotation_period_s: float = spec(0.0, 'rotation period of the small body (0: the paper\'s fixed sun; Ryugu '
                                         '7.63 h = 27468 s)', 's', lo=0.0, hi=1e7)
    site_latitude_rad: float = spec(0.0, 'latitude of the site (asteroid day)', edge=DEG, lo=-90.0, hi=90.0)
    local_time_start_h: float = spec(8.0, 'local solar time at t = 0 (asteroid day; 12: noon)', 'h', lo=0.0, hi=24.0,
                                     hi_open=True)
    sun_rate_hz: float = spec(10.0, 'sun-sensor sample rate: a sample at each tick whose interval holds a '
                                    'multiple of its period (deprover_control.ticks.sample_due)', 'Hz',
                              lo=0.0, hi=1000.0, lo_open=True)
    temperature_rate_hz: float = spec(1.0, 'thermometer sample rate, the same rule', 'Hz', lo=0.0, hi=1000.0,
                                      lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def height_a_m(self) -> float:
        """h_A = ratio_h h [m]."""
        return self.ratio_h * self.height_m

    @property
    def height_b_m(self) -> float:
        """h_B = (1 - ratio_h) h [m]."""
        return (1.0 - self.ratio_h) * self.height_m

    @property
    def mass_a_kg(self) -> float:
        """m_A = ratio_h M (uniform density) [kg]."""
        return self.ratio_h * self.mass_kg

    @property
    def mass_b_kg(self) -> float:
        """m_B = (1 - ratio_h) M [kg]."""
        return (1.0 - self.ratio_h) * self.mass_kg

    @property
    def hinge_in_a(self) -> tuple[float, float]:
        """Hinge P1 in A's body frame from A's centre of mass [m]."""
        return hinge_offsets(self.width_m, self.height_a_m, self.height_b_m)[0]

    @property
    def hinge_in_b(self) -> tuple[float, float]:
        """Hinge P1 in B's body frame from B's centre of mass [m]."""
        return hinge_offsets(self.width_m, self.height_a_m, self.height_b_m)[1]

    @property
    def hinge_gravity_torque_nm(self) -> float:
        """The larger body's weight times its lever about the hinge: an upper bound of the
        gravity torque on the hinge in any pose [N m]."""
        lever_a, lever_b = math.hypot(*self.hinge_in_a), math.hypot(*self.hinge_in_b)
        return self.gravity_mps2 * max(self.mass_a_kg * lever_a, self.mass_b_kg * lever_b)

    @property
    def escape_velocity_mps(self) -> float:
        """sqrt(2 g R) [m/s]."""
        return escape_velocity_mps(self.gravity_mps2, self.body_radius_m)

    @property
    def sun_vector(self) -> tuple[float, float, float]:
        """Unit vector to the sun: (cos el cos az, cos el sin az, sin el)."""
        el, az = self.sun_elevation_rad, self.sun_azimuth_rad
        return (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))

    @property
    def sun_angle_world_rad(self) -> float:
        """Direction of the sun projected on the X-Z plane, from +X toward +Z [rad]."""
        sx, _, sz = self.sun_vector
        return math.atan2(sz, sx)

    @property
    def rotating(self) -> bool:
        return self.rotation_period_s > 0.0

    def sun_at(self, t_s: float) -> tuple[float, float]:
        """(elevation, azimuth from +X toward +Y) of the sun at sim time t [rad]: the fixed sun,
        or on a rotating body the equinox sun at the site's local solar time (hour angle
        H = 2 pi (h - 12) / 24): direction (E, N, U) = (-sin H, -sin(lat) cos H, cos(lat) cos H)."""
        if not self.rotating:
            return self.sun_elevation_rad, self.sun_azimuth_rad
        hour = (self.local_time_start_h + 24.0 * t_s / self.rotation_period_s) % 24.0
        h = 2.0 * math.pi * (hour - 12.0) / 24.0
        lat = self.site_latitude_rad
        e, n, u = -math.sin(h), -math.sin(lat) * math.cos(h), math.cos(lat) * math.cos(h)
        return math.asin(max(-1.0, min(1.0, u))), math.atan2(n, e)

    def sun_angle_world_at(self, t_s: float) -> float:
        """`sun_angle_world_rad` at sim time t (the sun above or below the horizon) [rad]."""
        el, az = self.sun_at(t_s)
        return math.atan2(math.sin(el), math.cos(el) * math.cos(az))

    @property
    def lid_on_ground_rad(self) -> float:
        """Hinge angle at which the opened lid of the upright rover reaches the ground beside B
        [rad]: past pi its outer corner (r, -h_A from the hinge at height h_B) comes down to
        z = 0 when h_B = r sin(a) + h_A cos(a), theta = pi + a; 3 pi / 2 if it hangs clear."""
        r, h_a, h_b = self.width_m, self.height_a_m, self.height_b_m
        reach = math.hypot(r, h_a)
        if h_b >= reach:
            return 1.5 * math.pi
        return math.pi + math.asin(h_b / reach) - math.atan2(h_a, r)

    @property
    def initial_attitude_rad(self) -> float:
        """theta_R at the start: 0 (radiator up) for deploy A, pi for deploy B [rad]."""
        return 0.0 if self.deploy == 'A' else math.pi

    @property
    def sun_period_ns(self) -> int:
        """Sun-sensor sample period [ns]."""
        return int(round(NS_PER_S / self.sun_rate_hz))

    @property
    def temperature_period_ns(self) -> int:
        """Thermometer sample period [ns]."""
        return int(round(NS_PER_S / self.temperature_rate_hz))
