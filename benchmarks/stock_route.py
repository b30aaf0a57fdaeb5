"""Mitsuba's stock route beside the renderer (issue 3's comparison; ``bench_render --stock``).

Mitsuba's own ``path`` integrator (direct light only) with an orthographic camera over the first
detector, made white Lambertian, and the Sun as a far uniform area-light disk; filter removed
and limb darkening off in both. Time to equal relative noise on the peak pixels. With the ND
window kept the stock image is 0: NEE shadow rays cannot cross a ``dielectric``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy_tracers import absorptance_table
from render_probes import timed_render

NOISE_TARGET = 0.01  # relative noise at which the stock and renderer times are compared


def peak_pixels(profile: np.ndarray, level: float = 0.5) -> np.ndarray:
    """Indices of the pixels at or above ``level`` times the profile's maximum."""
    return np.flatnonzero(profile >= level * profile.max())


def median_rel(value: np.ndarray, err: np.ndarray, idx: np.ndarray) -> float:
    return float(np.median(err[idx] / value[idx]))


def stock_scene(built, sun: tuple[float, float, float], spp: int, distance_mm: float = 1e6):
    """Stock Mitsuba scene of the same parts: ``path`` (direct light only) with an orthographic
    camera looking down on the first detector, made white Lambertian (ρ = 1, so the camera sees
    L = E/π), and the Sun as a uniform area-light disk ``distance_mm`` away."""
    from sunsim.geometry.mitsuba_scene import to_mitsuba_mesh
    from sunsim.jit import mitsuba_module
    from sunsim.physics.sun import SunModel

    mi = mitsuba_module()
    tf = mi.ScalarTransform4f
    desc = built.description
    white = mi.load_dict({"type": "twosided", "material": {
        "type": "diffuse", "reflectance": {"type": "uniform", "value": 1.0}}})
    shapes = {p.name: to_mitsuba_mesh(
        p.name, p.mesh,
        white if p.role == "detector" else built.bsdfs[built.materials.index(p.material)])
        for p in built.parts}
    model = SunModel.from_scene(desc.sun)
    radius = model.angular_radius_rad
    radiance = model.irradiance_w_m2 / (math.pi * math.sin(radius) ** 2)
    s = np.asarray(sun)
    r_disk = distance_mm * math.tan(radius)
    det = desc.detector[0]
    cx, cy, cz = (float(c) for c in det.center)
    half_x, half_y = det.cols * det.pitch_x / 2, det.rows * det.pitch_y / 2
    if any(det.tilt_deg) or det.rotation_deg % 360.0 != 0.0:
        raise ValueError("the stock camera assumes an untilted, unrotated first detector")
    return mi.load_dict({
        "type": "scene", **shapes,
        "integrator": {"type": "path", "max_depth": 2},
        "sun": {"type": "disk",
                "to_world": tf().look_at(origin=list(distance_mm * s), target=[0, 0, 0],
                                         up=[0, 1, 0]) @ tf().scale([r_disk, r_disk, 1.0]),
                "emitter": {"type": "area",
                            "radiance": {"type": "uniform", "value": radiance}}},
        "sensor": {
            "type": "orthographic", "near_clip": 1e-3, "far_clip": 10.0,
            # local x spans [-1, 1] and y [-1/aspect, 1/aspect]: scale both to the pixel grid
            "to_world": tf().look_at(origin=[cx, cy, cz + 1.0], target=[cx, cy, cz],
                                     up=[0, 1, 0])
            @ tf().scale([half_x, half_y * det.cols / det.rows, 1.0]),
            "film": {"type": "hdrfilm", "width": det.cols, "height": det.rows,
                     "rfilter": {"type": "box"}, "pixel_format": "luminance"},
            "sampler": {"type": "independent", "sample_count": spp}},
    })


def bench_stock(desc, sun, args) -> dict[str, Any]:
    """Time to equal relative noise on the peak pixels: renderer against stock ``path``."""
    from sunsim.geometry.mitsuba_scene import build_scene
    from sunsim.jit import mitsuba_module
    from sunsim.transport.settings import RenderSettings
    from sunsim.transport.tracer import Case, LightTracer

    mi = mitsuba_module()
    plain = desc.with_updates({"filter": None, "sun.limb_darkening": "none",
                               "sun.limb_coefficients": []})
    built = build_scene(plain)
    det = plain.detector[0]
    n_det = det.rows * det.cols
    tracer = LightTracer(built)
    case = Case(sun=sun)
    tracer.render([case], RenderSettings(rays=1 << 16, seed=99))  # compile
    best = []
    for seed in (5, 6):
        tally, t_r, st = timed_render(tracer, [case], RenderSettings(rays=args.stock_rays,
                                                                     seed=seed))
        best.append((t_r - st["backend_ms"] / 1e3, tally))
    t_r, tally = min(best, key=lambda b: b[0])
    p_r = tally.power[0, 0, :n_det]
    e_r = tally.stderr()[0, 0, :n_det]
    idx = peak_pixels(p_r)
    rel_r = median_rel(p_r, e_r, idx)

    scene = stock_scene(built, sun, args.stock_spp)
    np.asarray(mi.render(scene, seed=0))  # compile
    images, times = [], []
    for k in range(args.stock_repeats):
        t0 = time.perf_counter()
        img = np.asarray(mi.render(scene, seed=k + 1))
        times.append(time.perf_counter() - t0)
        images.append(img.reshape(-1)[:n_det].astype(float))
    stack = np.stack(images)
    area_m2 = det.pitch_x * det.pitch_y * 1e-6
    mean = stack.mean(axis=0) * math.pi * area_m2  # W on a white (ρ = 1) pixel
    flipped = float(np.dot(mean[::-1], p_r)) > float(np.dot(mean, p_r))
    if flipped:
        stack, mean = stack[:, ::-1], mean[::-1]
    std = stack.std(axis=0, ddof=1) * math.pi * area_m2  # one render's noise
    rel_s = median_rel(mean, std, idx)
    t_s = float(np.min(times))
    # direct absorbed by silicon at the sun's incidence, for the power cross-check
    with_glass = stock_scene(build_scene(desc), sun, 64)
    glass_peak = float(np.asarray(mi.render(with_glass, seed=1)).max())
    mat = plain.material(det.material)
    cos_i = np.array([sun[2]])
    expect = float(absorptance_table(mat, cos_i)[0])
    return {
        "renderer_time_s": t_r, "renderer_rays": args.stock_rays, "renderer_rel": rel_r,
        "stock_time_s": t_s, "stock_spp": args.stock_spp, "stock_repeats": args.stock_repeats,
        "stock_rel": rel_s, "peak_pixels": len(idx), "flipped": flipped,
        "renderer_t_eq": t_r * (rel_r / NOISE_TARGET) ** 2,
        "stock_t_eq": t_s * (rel_s / NOISE_TARGET) ** 2,
        "power_ratio": float(p_r[idx].sum() / mean[idx].sum()), "power_ratio_expected": expect,
        "with_filter_peak": glass_peak,
    }
