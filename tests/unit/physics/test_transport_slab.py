"""The closed-form window slab (sunsim.transport.slab) against the filter law and the launch's
own back-trace, and the MIS weight's partition of unity."""

import math

import numpy as np
import pytest

from sunsim.description import presets
from sunsim.geometry.mitsuba_scene import build_scene
from sunsim.jit import mitsuba_module
from sunsim.physics.filter import FilterModel
from sunsim.transport import sources
from sunsim.transport.detectors import power_heuristic
from sunsim.transport.slab import GHOST_OFFSET_MM, WindowSlab
from sunsim.transport.tracer import LightTracer

mi = mitsuba_module()
import drjit as dr  # noqa: E402

LANES = 1 << 20


@pytest.fixture(scope="module")
def light_window():
    desc = presets.load("suparco-dss").with_updates({"filter.optical_density": 0.3})
    return desc, LightTracer(build_scene(desc))


def launch(tracer, theta_deg: float, seed: int = 1):
    rng = np.random.default_rng(seed)
    th = math.radians(theta_deg)
    toward = mi.Vector3f(math.sin(th), 0.0, math.cos(th))
    x = mi.Float(rng.uniform(-1.0, 1.0, LANES).astype(np.float32))
    y = mi.Float(rng.uniform(5.0, 7.0, LANES).astype(np.float32))
    s_pol = mi.Bool(rng.uniform(size=LANES) < 0.5)
    u_ghost = mi.Float(rng.uniform(size=LANES).astype(np.float32))
    out = tracer.slab.launch(x, y, toward, s_pol, tracer.fresnel_s, tracer.fresnel_p, u_ghost)
    return toward, x, y, out


def vec(v) -> np.ndarray:
    """(LANES, 3) Float64 array of a Dr.Jit 3-vector (literal components broadcast)."""
    return np.column_stack([np.broadcast_to(np.asarray(c.numpy(), float), (LANES,))
                            for c in (v.x, v.y, v.z)])


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 60.0])
def test_the_straight_share_is_the_filter_law_and_the_ghost_share_its_face_reflectance(
        light_window, theta_deg):
    desc, tracer = light_window
    _, _, _, (_, _, beta, ghost, valid) = launch(tracer, theta_deg)
    beta, ghost = beta.numpy().astype(float), ghost.numpy()
    assert valid.numpy().all()
    model = FilterModel.from_scene(desc.filter)
    th = math.radians(theta_deg)
    straight = np.where(ghost, 0.0, beta)
    expect = float(model.transmittance(np.array(th)))  # ½Σ(1 − R)²·T_i, direct beam
    err = straight.std() / math.sqrt(LANES)
    assert abs(straight.mean() - expect) < 5 * err + 1e-6 * expect, (straight.mean(), expect)
    r = float(model.face_reflectance(np.array(th)))
    assert abs(ghost.mean() - r) < 5 * math.sqrt(r * (1 - r) / LANES) + 1e-4


def test_both_branches_sit_on_the_launch_back_trace(light_window):
    _, tracer = light_window
    slab = tracer.slab
    toward, x, y, (origin, direction, _, ghost, _) = launch(tracer, 25.0)
    d = vec(toward)[0]
    o, w = vec(origin), vec(direction)
    g = ghost.numpy()
    xy = np.column_stack([x.numpy(), y.numpy()])
    # straight lanes: going along −s, they reach the aimed mask point
    s = ~g
    t = (o[s, 2] - slab.z_mask) / d[2]
    np.testing.assert_allclose(o[s, :2] - t[:, None] * d[:2], xy[s], atol=2e-5)
    np.testing.assert_allclose(w[s], np.broadcast_to(-d, w[s].shape), atol=1e-6)
    # ghost lanes: back along their upward path to the bottom face, they are where the
    # back-traced launch ray leaves the glass
    launch_pt = sources.back_trace(x, y, slab.z_mask, tracer.z_launch, tracer.glass_above,
                                   slab.n, toward)
    lp = vec(launch_pt)
    bottom = o[g] - GHOST_OFFSET_MM * w[g]
    np.testing.assert_allclose(bottom[:, 2], slab.z_bottom, atol=1e-5)
    # the launch ray falls to the top face in air, then runs in the glass down to the bottom
    top = lp[g, :2] - (lp[g, 2:3] - slab.z_top) * d[:2] / d[2]
    sin_t = math.hypot(d[0], d[1]) / slab.n
    run = (slab.z_top - slab.z_bottom) * sin_t / math.sqrt(1 - sin_t**2)
    h = d[:2] / math.hypot(d[0], d[1])
    np.testing.assert_allclose(top - run * h, bottom[:, :2], atol=2e-5)
    # the ghost goes up at the refracted angle, away from the source side
    np.testing.assert_allclose(w[g][:, 2], math.sqrt(1 - sin_t**2), atol=1e-6)


def test_substrate_filters_are_traced():
    desc = presets.load("suparco-dss").with_updates({"filter.placement": "substrate-bottom"})
    assert WindowSlab.of(build_scene(desc), 1.0) is None


def test_the_mis_weights_of_two_techniques_sum_to_one():
    a = mi.Float([1e-3, 0.5, 2.0, 1e5, 7.0, 3.0])
    b = mi.Float([2.0, 0.5, 1e-3, 1e4, 0.0, 1e-30])
    total = (power_heuristic(a, b) + power_heuristic(b, a)).numpy()
    np.testing.assert_allclose(total, 1.0, rtol=1e-6)
    assert power_heuristic(mi.Float(0.0), mi.Float(1.0)).numpy()[0] == 0.0
    assert dr.all(power_heuristic(mi.Float(3.0), mi.Float(0.0)) == 1.0)
