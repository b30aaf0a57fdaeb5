"""Pixel grids inside Dr.Jit kernels: locating hits, and connecting scattering points to them.

Connection (next-event estimation towards the detectors) is what keeps stray light smooth:
every diffuse or glossy scattering vertex sends its flux straight to a uniformly sampled point
of each detector, instead of waiting for the random walk to land on a 0.1 mm-high pixel row.
Any glass on the way counts as an occluder; the random walk carries those paths instead. A
path's own next hit on a detector it was connected to is counted too: both estimates carry their
multiple-importance weight (:func:`power_heuristic`), from the connection's solid-angle pdf
(:meth:`DetectorGrids.solid_angle_pdf`) and the BSDF's sampling pdf.

:class:`Accumulator` bins the deposits by a :class:`~sunsim.transport.tally.TallyLayout`: one
bin per pixel, or row sums, column sums and a window (image sensors).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sunsim.description.model import SensorDescription
from sunsim.jit import mitsuba_module
from sunsim.transport.tally import TallyLayout

mi = mitsuba_module()
import drjit as dr  # noqa: E402  (after the preflight)


def absorptance(material, cos_theta):
    """Fraction a detector surface absorbs at incidence cos θ (its material's complement)."""
    if material.kind == "absorber":
        return mi.Float(1.0)
    if material.kind == "diffuse":
        return mi.Float(1.0 - material.reflectance)
    if material.kind in ("conductor", "roughconductor"):
        f = mi.fresnel_conductor(dr.abs(cos_theta), mi.Complex2f(material.eta, material.k))
        return 1.0 - material.reflectance * f
    f, _, _, _ = mi.fresnel(dr.abs(cos_theta), material.ior)
    return 1.0 - f


class PixelHit(NamedTuple):
    """Where a deposit lands, as Dr.Jit UInt32 arrays: detector index, grid row and column, and
    the flat pixel index over all detectors."""

    det: object
    row: object
    col: object
    flat: object


class DetectorGrids:
    """The sensor's pixel grids: flat pixel indices, active areas and connection sampling."""

    def __init__(self, desc: SensorDescription) -> None:
        self.desc = desc
        self.offsets = np.cumsum([0] + [d.rows * d.cols for d in desc.detector])
        self.to_world = [d.to_world() for d in desc.detector]
        self.to_local = [np.linalg.inv(m) for m in self.to_world]
        self.materials = [desc.material(d.material) for d in desc.detector]
        #: Sampled area (mm²) of each detector's grid, for the connection pdf.
        self.areas_mm2 = mi.Float(np.array([d.size[0] * d.size[1] for d in desc.detector],
                                           np.float32))

    def from_local(self, k: int, lx, ly):
        """(:class:`PixelHit`, on an active area) of local point (lx, ly) mm on detector k."""
        det = self.desc.detector[k]
        fx = lx / det.pitch_x + det.cols / 2
        fy = ly / det.pitch_y + det.rows / 2
        col, row = dr.floor(fx), dr.floor(fy)
        inside = (col >= 0) & (col < det.cols) & (row >= 0) & (row < det.rows)
        dx = (fx - col - 0.5) * det.pitch_x
        dy = (fy - row - 0.5) * det.pitch_y
        on_active = (dr.abs(dx) <= det.active_width / 2) & (dr.abs(dy) <= det.active_height / 2)
        row_u, col_u = mi.UInt32(dr.maximum(row, 0)), mi.UInt32(dr.maximum(col, 0))
        flat = int(self.offsets[k]) + row_u * det.cols + col_u
        return PixelHit(mi.UInt32(k), row_u, col_u, flat), inside & on_active

    def locate(self, p, part, is_det):
        """The :class:`PixelHit` under world point ``p`` and whether it is on an active area."""
        hit = PixelHit(mi.UInt32(0), mi.UInt32(0), mi.UInt32(0), mi.UInt32(0))
        ok = mi.Bool(False)
        for k in range(len(self.desc.detector)):
            m = self.to_local[k]
            lx = float(m[0, 0]) * p.x + float(m[0, 1]) * p.y + float(m[0, 2]) * p.z + float(m[0, 3])
            ly = float(m[1, 0]) * p.x + float(m[1, 1]) * p.y + float(m[1, 2]) * p.z + float(m[1, 3])
            here, on = self.from_local(k, lx, ly)
            sel = is_det & (part == k) & on
            hit = PixelHit(*(dr.select(sel, a, b) for a, b in zip(here, hit, strict=True)))
            ok |= sel
        return hit, ok

    def connection(self, si, k: int, u):
        """A uniformly sampled point of detector ``k``'s whole grid (area A, mm²) seen from
        ``si``: ``(direction, geometry, PixelHit, on_active, q, pdf)`` where ``geometry`` =
        cos θ_det / d² · A · absorptance (1/sr·… so that f·cos θ_o · geometry is the fraction of
        the vertex's flux absorbed there), zero when the point faces away, and ``pdf`` the
        direction's density in solid angle (1/sr)."""
        det = self.desc.detector[k]
        w, h = det.size
        lx, ly = (u.x - 0.5) * w, (u.y - 0.5) * h
        m = self.to_world[k]
        q = mi.Point3f(float(m[0, 0]) * lx + float(m[0, 1]) * ly + float(m[0, 3]),
                       float(m[1, 0]) * lx + float(m[1, 1]) * ly + float(m[1, 3]),
                       float(m[2, 0]) * lx + float(m[2, 1]) * ly + float(m[2, 3]))
        normal = mi.Vector3f(float(m[0, 2]), float(m[1, 2]), float(m[2, 2]))
        d = q - si.p
        dist2 = dr.squared_norm(d)
        wo = d * dr.rsqrt(dist2)
        cos_det = -dr.dot(wo, normal)  # light must arrive on the detector's front (+z) side
        hit, on = self.from_local(k, lx, ly)
        geometry = dr.select(cos_det > 0.0, cos_det / dist2 * (w * h)
                             * absorptance(self.materials[k], cos_det), 0.0)
        pdf = dist2 / (dr.maximum(cos_det, 1e-12) * (w * h))
        return wo, geometry, hit, on & (cos_det > 0.0), q, pdf

    def solid_angle_pdf(self, si, part, is_det):
        """The density (1/sr) with which :meth:`connection` from the previous vertex would have
        picked the direction of ``si`` (a detector hit from the front, ``part`` its index)."""
        area = dr.gather(mi.Float, self.areas_mm2, part, is_det)
        cos_det = dr.maximum(mi.Frame3f.cos_theta(si.wi), 1e-12)
        return dr.square(si.t) / (cos_det * area)


def power_heuristic(pdf_this, pdf_other):
    """MIS weight (power 2) of the technique with density ``pdf_this``; 1 where the other
    cannot sample the path. In ratio form: squares of pdfs of ~10⁵ stay finite in Float32."""
    ratio = pdf_other / dr.maximum(pdf_this, 1e-30)
    return dr.select(pdf_this > 0.0, 1.0 / (1.0 + ratio * ratio), 0.0)


class Accumulator:
    """The Float64 sums of weights and of squared weights of one render, binned per case.

    Bin of a deposit: ``(component · padded_cases + case) · bins_per_case + bin``, with ``bin``
    the flat pixel (pixel layout) or, per detector, its row, its column and, inside the case's
    window, its window pixel (marginal layout: three scatters per deposit). Window origins are a
    data array, so a new sweep reuses the compiled kernel; only the window size is baked in.
    """

    def __init__(self, layout: TallyLayout, n_components: int, padded_cases: int,
                 origins: np.ndarray | None = None) -> None:
        layout.check_memory(n_components, padded_cases)
        self.layout = layout
        self.padded = padded_cases
        # Opaque: the case count enters the kernels as a value, not a literal (compile once).
        self.n_cases = dr.opaque(mi.UInt32, padded_cases)
        size = n_components * padded_cases * layout.bins_per_case
        self.acc = dr.zeros(mi.Float64, size)
        self.acc2 = dr.zeros(mi.Float64, size)
        self.origins = None
        if layout.marginal:
            # (case, detector, 2) -> flat Int32; padded cases repeat the last real case
            o = np.asarray(origins, np.int64)
            o = np.concatenate([o, np.repeat(o[-1:], padded_cases - o.shape[0], axis=0)])
            self.origins = mi.Int32(o.reshape(-1).astype(np.int32))

    def eval(self) -> None:
        dr.eval(self.acc, self.acc2)

    def numpy(self) -> tuple[np.ndarray, np.ndarray]:
        """(sums, sums of squares) shaped (component, padded case, bin)."""
        shape = (-1, self.padded, self.layout.bins_per_case)
        return self.acc.numpy().reshape(shape), self.acc2.numpy().reshape(shape)

    def _scatter(self, slot, value, active) -> None:
        dr.scatter_reduce(dr.ReduceOp.Add, self.acc, value, slot, active)
        dr.scatter_reduce(dr.ReduceOp.Add, self.acc2, value * value, slot, active)

    def add(self, comp, case, hit: PixelHit, value, active) -> None:
        """Deposit Float64 ``value`` (W) of component ``comp`` and case ``case`` at ``hit``."""
        layout = self.layout
        base = (comp * self.n_cases + case) * layout.bins_per_case
        if not layout.marginal:
            self._scatter(base + hit.flat, value, active)
            return
        n_det = len(layout.detectors)
        for k, b in enumerate(layout.detectors):
            on = active & (hit.det == k)
            start = base + b.offset
            self._scatter(start + hit.row, value, on)
            self._scatter(start + b.rows + hit.col, value, on)
            o = (case * n_det + k) * 2
            wr = mi.Int32(hit.row) - dr.gather(mi.Int32, self.origins, o, on)
            wc = mi.Int32(hit.col) - dr.gather(mi.Int32, self.origins, o + 1, on)
            inside = on & (wr >= 0) & (wr < b.win_rows) & (wc >= 0) & (wc < b.win_cols)
            win = mi.UInt32(dr.maximum(wr, 0) * b.win_cols + dr.maximum(wc, 0))
            self._scatter(start + b.rows + b.cols + win, value, inside)
