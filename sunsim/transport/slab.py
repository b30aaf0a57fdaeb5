"""Closed-form crossing of a window filter: rays start at the mask plane, the glass as a weight.

A window filter is a plane-parallel slab above the mask with nothing else above the mask top. A
sun ray aimed at mask-plane point (x, y) enters the top face, crosses the glass and leaves the
bottom face on a line the geometry fixes (:func:`sunsim.transport.sources.back_trace`). A traced
walk spends three segments and two Fresnel draws on that. Here, per polarisation state (s or
p, as the walk carries it):

- the top face transmits the share 1 − R (R = the face's reflectance at the ray's incidence):
  a weight, since the light the top face reflects leaves upwards and meets nothing;
- the glass transmits a = exp(−σ·t/cos θ_t) (Beer–Lambert along the refracted path);
- the bottom face reflects with probability R, as the walk would draw it: that share starts
  inside the glass at the bottom face, going up (the internal ghosts stay in, traced from
  there); the rest starts just above the mask point, going down.

Both branches carry (1 − R)·a, so the straight-through light has the expectation
(1 − R)²·a, exactly what the traced walk gives. A lane whose crossing would leave the slab's
footprint (its entry or exit point outside the faces) is not closed-form: the tracer launches it
above everything and traces it as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sunsim.geometry.mitsuba_scene import SensorScene
from sunsim.jit import mitsuba_module
from sunsim.transport.sources import lerp_table, slab_crossing

#: Path length (mm) a ghost lane starts inside the glass, off the bottom face, so that its first
#: intersection is the top face and never the face it starts on; its absorption is weighted in.
GHOST_OFFSET_MM = 1e-3
#: Entry and exit points must lie this far (mm) inside the faces' footprint to be closed-form.
FOOTPRINT_MARGIN_MM = 1e-3


@dataclass(frozen=True)
class WindowSlab:
    """A window filter's slab: heights (mm), footprint (mm), index and absorption (1/mm).

    .. list-table::
       :header-rows: 1

       * - field
         - meaning
       * - ``z_mask``, ``z_bottom``, ``z_top``
         - mask top, glass bottom face, glass top face (mm)
       * - ``x0``, ``x1``, ``y0``, ``y1``
         - the faces' footprint (mm)
       * - ``n``
         - refractive index
       * - ``sigma``
         - absorption coefficient (1/mm): T_i = exp(−σ·path)
    """

    z_mask: float
    z_bottom: float
    z_top: float
    x0: float
    x1: float
    y0: float
    y1: float
    n: float
    sigma: float

    @classmethod
    def of(cls, built: SensorScene, sigma: float) -> WindowSlab | None:
        """The scene's window slab, or None where the closed form does not apply (no filter, a
        substrate filter, or any other part reaching above the mask top)."""
        desc = built.description
        flt = desc.filter
        if flt is None or flt.placement != "window":
            return None
        z_mask = desc.mask.top_z
        glass = [p for p in built.parts if p.role == "filter"]
        others = [p for p in built.parts if p.role != "filter"]
        if len(glass) != 1 or any(float(p.mesh.bounds[1, 2]) > z_mask + 1e-9 for p in others):
            return None
        b = glass[0].mesh.bounds
        return cls(z_mask, float(b[0, 2]), float(b[1, 2]), float(b[0, 0]), float(b[1, 0]),
                   float(b[0, 1]), float(b[1, 1]), float(flt.refractive_index), sigma)

    def launch(self, x, y, toward_source, s_polarised, fresnel_s, fresnel_p, u_ghost):
        """Start of the lanes aimed at mask point (x, y): ``(origin, direction, beta, ghost,
        valid)``; ``beta`` is the slab's weight, ``ghost`` marks the lanes reflected at the
        bottom face (their light has scattered), ``valid`` the closed-form lanes."""
        mi = mitsuba_module()
        import drjit as dr

        c = slab_crossing(toward_source, self.n)
        hx, hy, sin_t, cos_t = c.hx, c.hy, c.sin_t, c.cos_t
        gap = self.z_bottom - self.z_mask
        thick = self.z_top - self.z_bottom
        run_air = gap * c.tan_air
        bx, by = x + hx * run_air, y + hy * run_air
        run_glass = thick * c.tan_glass
        tx, ty = bx + hx * run_glass, by + hy * run_glass
        m = FOOTPRINT_MARGIN_MM
        valid = mi.Bool(True)
        for px, py in ((bx, by), (tx, ty)):
            valid &= ((px > self.x0 + m) & (px < self.x1 - m)
                      & (py > self.y0 + m) & (py < self.y1 - m))
        cos_i = dr.maximum(toward_source.z, 1e-6)
        refl = dr.select(s_polarised, lerp_table(fresnel_s, cos_i), lerp_table(fresnel_p, cos_i))
        beta = (1.0 - refl) * dr.exp(-self.sigma * thick / cos_t)
        ghost = u_ghost < refl
        # straight-through: halfway down the empty gap, on the aimed line
        half = 0.5 * run_air
        origin = mi.Point3f(x + hx * half, y + hy * half, self.z_mask + 0.5 * gap)
        direction = -toward_source
        # ghost: reflected at the bottom face, going up inside the glass
        up = mi.Vector3f(-hx * sin_t, -hy * sin_t, cos_t)
        ghost_origin = mi.Point3f(bx, by, self.z_bottom) + up * GHOST_OFFSET_MM
        origin = dr.select(ghost, ghost_origin, origin)
        direction = dr.select(ghost, up, direction)
        beta = dr.select(ghost, beta * math.exp(-self.sigma * GHOST_OFFSET_MM), beta)
        return origin, direction, beta, ghost, valid
