"""Dr.Jit samplers for the sources and for ray launch through the sensor's openings.

Rays start on a launch plane above every part. Each ray picks an opening, a point on the mask's
top plane inside that opening's footprint (grown by a margin), and a direction from the Sun's
limb-darkened disk or the Earth's disk. The launch point is that mask point traced back along the
direction through the plane-parallel glass above the mask, so a ray whose path is not scattered
arrives exactly where it was aimed. Weights carry flux in watts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sunsim.jit import mitsuba_module
from sunsim.optics.sun import SunModel
from sunsim.scenes.geometry import filter_z_range
from sunsim.scenes.model import SensorDescription

MM2_TO_M2 = 1e-6
INVERSE_CDF_SIZE = 4096


@dataclass(frozen=True)
class LaunchRegion:
    """Oriented rectangles on the mask top plane: centre (mm), axes u, v (unit), half sizes (mm)."""

    centres: np.ndarray
    u_axes: np.ndarray
    half_u: np.ndarray
    half_v: np.ndarray

    @property
    def areas_mm2(self) -> np.ndarray:
        return 4.0 * self.half_u * self.half_v


def launch_region(desc: SensorDescription, margin_mm: float) -> LaunchRegion:
    """The openings' footprints on the mask top plane, each grown by ``margin_mm``."""
    centres, axes, hu, hv = [], [], [], []
    for op in desc.mask.openings:
        centres.append(op.center)
        if op.kind == "slit":
            th = math.radians(op.orientation_deg)
            axes.append((math.cos(th), math.sin(th)))
            hu.append(op.length / 2 + margin_mm)
            hv.append(op.width / 2 + margin_mm)
        else:
            axes.append((1.0, 0.0))
            hu.append(op.diameter / 2 + margin_mm)
            hv.append(op.diameter / 2 + margin_mm)
    return LaunchRegion(np.array(centres, float), np.array(axes, float), np.array(hu), np.array(hv))


def glass_above_mask_mm(desc: SensorDescription) -> float:
    """Thickness of filter glass between the launch plane and the mask top (mm)."""
    flt = desc.filter
    if flt is None:
        return 0.0
    bottom, _ = filter_z_range(flt, desc.mask)
    return flt.thickness if bottom >= desc.mask.top_z else 0.0


def sun_inverse_cdf(sun: SunModel) -> np.ndarray:
    """Angular radius r (rad) at uniformly spaced CDF values u in [0, 1], for linear lookup."""
    r, cdf = sun.radial_cdf_table(INVERSE_CDF_SIZE)
    u = np.linspace(0.0, 1.0, INVERSE_CDF_SIZE)
    return np.interp(u, cdf, r)


def lerp_table(table, u):
    """Linear interpolation of a uniformly tabulated function on [0, 1] (Dr.Jit arrays)."""
    mi = mitsuba_module()
    import drjit as dr

    n = dr.width(table)
    x = dr.clip(u, 0.0, 1.0) * (n - 1)
    i = mi.UInt32(dr.minimum(dr.floor(x), n - 2))
    f = x - mi.Float(i)
    return dr.lerp(dr.gather(mi.Float, table, i), dr.gather(mi.Float, table, i + 1), f)


def sample_disk_direction(centre, radius_table, u1, u2):
    """A direction within a disk around unit vector ``centre``; radius from an inverse-CDF table."""
    mi = mitsuba_module()
    import drjit as dr

    r = lerp_table(radius_table, u1)
    phi = 2.0 * math.pi * u2
    s, c = dr.sincos(phi)
    sr, cr = dr.sincos(r)
    return mi.Frame3f(centre).to_world(mi.Vector3f(sr * c, sr * s, cr))


def sample_cone_direction(axis, cos_max, u1, u2):
    """A direction uniform in solid angle within a cone of half-angle acos(cos_max)."""
    mi = mitsuba_module()
    import drjit as dr

    cos_t = 1.0 - u1 * (1.0 - cos_max)
    sin_t = dr.safe_sqrt(1.0 - cos_t * cos_t)
    s, c = dr.sincos(2.0 * math.pi * u2)
    return mi.Frame3f(axis).to_world(mi.Vector3f(sin_t * c, sin_t * s, cos_t))


def earth_radiance(direction, nadir, sun, centre_dist_km, radius_km, radiance_scale):
    """Radiance (W m⁻² sr⁻¹) of a Lambertian Earth along ``direction`` from the sensor.

    ``radiance_scale`` is a·E_sun/π; the terminator follows from ``sun``.
    """
    import drjit as dr

    centre = nadir * centre_dist_km
    b = dr.dot(direction, centre)
    disc = b * b - (centre_dist_km**2 - radius_km**2)
    hit = (disc >= 0.0) & (b > 0.0)
    t = b - dr.safe_sqrt(disc)
    normal = (direction * t - centre) / radius_km
    return dr.select(hit, radiance_scale * dr.maximum(dr.dot(normal, sun), 0.0), 0.0)


def launch_origin(region: LaunchRegion, z_mask: float, z_launch: float, glass_mm: float,
                  n_glass: float, toward_source, u_pick, u_a, u_b):
    """Pick an opening and a mask-plane point, and trace it back to the launch plane.

    Returns ``(origin, area_factor)``, where ``area_factor`` (mm²) is 1/pdf of the mask-plane
    point: the total grown area over the number of grown rectangles that hold it, which keeps
    overlapping footprints unbiased.
    """
    mi = mitsuba_module()
    import drjit as dr

    areas = region.areas_mm2
    total = float(areas.sum())
    cdf = np.cumsum(areas) / total
    x = mi.Float(0.0)
    y = mi.Float(0.0)
    for j in range(len(areas)):
        lo = 0.0 if j == 0 else float(cdf[j - 1])
        pick = (u_pick >= lo) & (u_pick < float(cdf[j])) if j < len(areas) - 1 else u_pick >= lo
        a = (2.0 * u_a - 1.0) * float(region.half_u[j])
        b = (2.0 * u_b - 1.0) * float(region.half_v[j])
        ux, uy = (float(c) for c in region.u_axes[j])
        cx, cy = (float(c) for c in region.centres[j])
        x = dr.select(pick, cx + a * ux - b * uy, x)
        y = dr.select(pick, cy + a * uy + b * ux, y)
    count = mi.Float(0.0)
    for j in range(len(areas)):
        ux, uy = (float(c) for c in region.u_axes[j])
        dx, dy = x - float(region.centres[j][0]), y - float(region.centres[j][1])
        inside = ((dr.abs(dx * ux + dy * uy) <= float(region.half_u[j]))
                  & (dr.abs(-dx * uy + dy * ux) <= float(region.half_v[j])))
        count += dr.select(inside, 1.0, 0.0)
    area_factor = total / dr.maximum(count, 1.0)
    # Back-trace through the slab: the horizontal run per unit height is tan θ in air and
    # tan θ_t in the glass.
    dz = dr.maximum(toward_source.z, 1e-6)
    horiz = dr.safe_sqrt(1.0 - dz * dz)
    tan_air = horiz / dz
    sin_t = horiz / n_glass
    tan_glass = sin_t / dr.safe_sqrt(1.0 - sin_t * sin_t)
    run = (z_launch - z_mask - glass_mm) * tan_air + glass_mm * tan_glass
    hx = dr.select(horiz > 0.0, toward_source.x / dr.maximum(horiz, 1e-12), 0.0)
    hy = dr.select(horiz > 0.0, toward_source.y / dr.maximum(horiz, 1e-12), 0.0)
    origin = mi.Point3f(x + hx * run, y + hy * run, z_launch)
    return origin, area_factor
