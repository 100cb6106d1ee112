"""Unit conversions used at the edges (CLI, dashboard, exports); the model is SI inside."""

from __future__ import annotations

GRAVITY_MPS2 = 9.81
"""Standard gravity [m/s²] used for rolling resistance and axle loads."""

KMH_PER_MPS = 3.6


def kmh_to_mps(speed_kmh: float) -> float:
    """Convert a speed from km/h to m/s."""
    return speed_kmh / KMH_PER_MPS


def j_to_kws(energy_j: float) -> float:
    """Convert an energy from J (W s) to kW s, the paper's unit."""
    return energy_j / 1000.0


def rpm_to_rad_s(speed_rpm: float) -> float:
    """Convert a rotational speed from rpm to rad/s."""
    return speed_rpm * 2.0 * 3.141592653589793 / 60.0
