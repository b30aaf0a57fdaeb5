"""The geometric field of a slit sensor: how far the Sun can move before its band leaves the
array (SPEC §11, docs/accuracy.md §5).

An axis sees the Sun while the whole band falls on the array,

    h·tan α + b(α) ≤ e,        b(α) = w/2 + h·tan θ☉ / cos² α,

with ``e`` the distance from the slit's foot to the array's end, ``w`` the slit width and
b the band's half-width in geometric optics: half the slit plus the penumbra of the solar disk
of angular radius θ☉ (at the scene's distance), stretched by 1/cos² α on the detector plane.
Solved for t = tan α this is the quadratic ``h·tan θ☉·t² + h·t + (w/2 + h·tan θ☉ − e) = 0``.
Diffraction widens the band further (docs/wave-optics.md), so the last fraction of a degree
inside this field can still read "clipped"; the accuracy run's field curve shows where.
"""

from __future__ import annotations

import math

from sunsim.constants import SUN_ANGULAR_RADIUS_1AU_DEG
from sunsim.description.model import SensorDescription
from sunsim.errors import SunsimInputError
from sunsim.sensors.design import axis_summaries


def edge_angle_deg(h_mm: float, edge_mm: float, half_slit_mm: float, tan_sun: float) -> float:
    """The largest α (deg) with h·tan α + w/2 + h·tan θ☉/cos² α ≤ edge (0 if none)."""
    c = half_slit_mm + h_mm * tan_sun - edge_mm
    if c >= 0.0:
        return 0.0
    if tan_sun == 0.0:
        return math.degrees(math.atan(-c / h_mm))
    a = h_mm * tan_sun
    t = (-h_mm + math.sqrt(h_mm * h_mm - 4.0 * a * c)) / (2.0 * a)
    return math.degrees(math.atan(t))


def geometric_field_deg(desc: SensorDescription) -> float:
    """Half-angle (deg) of the square field every measuring array covers with its whole band."""
    axes = axis_summaries(desc)
    if not axes:
        raise SunsimInputError("the scene has no measuring detector axis", field=desc.name)
    h = desc.mask.height
    tan_sun = math.tan(math.radians(SUN_ANGULAR_RADIUS_1AU_DEG / desc.sun.distance_au))
    out = math.inf
    for ax in axes:
        for edge_deg in (-ax.fov_min_deg, ax.fov_max_deg):
            edge = h * math.tan(math.radians(edge_deg))
            out = min(out, edge_angle_deg(h, edge, ax.opening_width_mm / 2, tan_sun))
    return out
