"""The PSD's physics (sunsim/sensors/psd/physics.py, docs/psd.md): the resistive layer's
network, the position formulas and the noise closed form. Nothing here renders."""

import math

import numpy as np
import pytest

from sunsim.constants import E_CHARGE_C, K_BOLTZMANN_J_K
from sunsim.sensors.psd.physics import (
    LAYOUTS,
    ElectrodeNetwork,
    PSDElectronics,
    centre_sigma_mm,
    position_sigma_mm,
)

N, L = 32, 9.0


@pytest.fixture(scope="module")
def nets():
    return {lay: ElectrodeNetwork.build(lay, N, L) for lay in LAYOUTS}


@pytest.mark.parametrize("layout", LAYOUTS)
def test_a_point_light_at_the_centre_splits_equally(nets, layout):
    net = nets[layout]
    # The centre of an even grid lies between four nodes: bilinear light on them.
    i = net.point_currents(np.array(0.0), np.array(0.0))
    per_layer = 2.0 if layout == "duo-lateral" else 1.0
    assert i.sum() == pytest.approx(per_layer, rel=1e-12)
    np.testing.assert_allclose(i, np.full(4, i.sum() / 4), rtol=1e-9)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_every_node_current_is_collected(nets, layout):
    """Kirchhoff: a node's shares sum to 1 per resistive layer (no current is lost)."""
    s = nets[layout].shares
    if layout == "duo-lateral":
        np.testing.assert_allclose(s[:2].sum(0), 1.0, atol=1e-12)
        np.testing.assert_allclose(s[2:].sum(0), 1.0, atol=1e-12)
    else:
        np.testing.assert_allclose(s.sum(0), 1.0, atol=1e-12)
    assert (s >= -1e-12).all()


def test_the_duo_lateral_position_is_exactly_linear(nets):
    net = nets["duo-lateral"]
    g = net.node_mm
    x, y = np.meshgrid(g, g)  # every node: the exact divider law holds at nodes
    px, py = net.position_mm(np.moveaxis(net.shares, 0, -1))
    np.testing.assert_allclose(px, x, atol=1e-12)
    np.testing.assert_allclose(py, y, atol=1e-12)
    assert net.gain == pytest.approx(1.0, abs=1e-12)
    # and the share of X2 is (x + L/2)/L, the uniform divider
    np.testing.assert_allclose(net.shares[1], (x + L / 2) / L, atol=1e-12)


def _distortion(net, frac):
    """|position error| (mm) at a point on the axis and at the diagonal corner, both at
    ``frac`` of the half-side."""
    r = frac * L / 2
    pts = np.array([[r, 0.0], [r, r]])
    px, py = net.position_mm(net.point_currents(pts[:, 0], pts[:, 1]))
    return np.hypot(px - pts[:, 0], py - pts[:, 1])


def test_the_tetra_lateral_simple_formula_shows_pincushion(nets):
    net = nets["tetra-lateral"]
    inner, outer = _distortion(net, 0.3), _distortion(net, 0.8)
    # the error grows towards the edges, and more along the diagonal (the corners)
    assert outer[1] > 5 * inner[1]
    assert outer[1] > 1.2 * outer[0]
    assert outer[1] > 0.15 * L / 2  # > 15 % of the half-side at 80 %: a gross distortion


def test_the_improved_formula_reduces_the_distortion_fourfold(nets):
    """The pin-cushion layout (corner electrodes, low-resistance border, S5991 type) read with
    Hamamatsu's improved formula against the edge-bar tetra-lateral read with the simple one:
    the largest |error| over the square of 80 % of the half-side falls by more than 4."""
    g = np.linspace(-0.8, 0.8, 17) * L / 2
    x, y = np.meshgrid(g, g)

    def worst(net):
        px, py = net.position_mm(net.point_currents(x, y))
        return float(np.hypot(px - x, py - y).max())

    tetra, pin = worst(nets["tetra-lateral"]), worst(nets["pincushion"])
    assert tetra / pin > 4.0, (tetra, pin)


def _chain(**kw):
    base = {"responsivity_a_w": 0.5, "dark_current_a": 50e-9, "interelectrode_ohm": 10e3,
            "voltage_noise_v_rthz": 10e-9, "temperature_k": 300.0, "integration_s": 1e-4,
            "full_scale_a": 4e-6, "bits": 16, "adc_noise_lsb": 0.5}
    return PSDElectronics(**{**base, **kw})


def test_the_noise_terms_are_the_closed_forms():
    c = _chain()
    i = np.array([1e-6, 2e-6, 0.5e-6, 0.0])
    t = c.noise_terms_a2(i)
    b = 0.5 / 1e-4
    np.testing.assert_allclose(t["shot"], 2 * E_CHARGE_C * i * b)
    np.testing.assert_allclose(t["johnson"], 4 * K_BOLTZMANN_J_K * 300.0 * b / 10e3)
    np.testing.assert_allclose(t["amplifier"], (10e-9 / 10e3) ** 2 * b)
    np.testing.assert_allclose(t["adc"], (4e-6 / 65535) ** 2 * (0.25 + 1 / 12))


@pytest.mark.parametrize("layout", ["duo-lateral", "pincushion"])
@pytest.mark.parametrize("where", [(0.0, 0.0), (2.5, -1.5)])
def test_the_position_noise_matches_the_closed_form(nets, layout, where):
    """σ of the position over N noisy readouts against the first-order closed form
    (shot + Johnson + amplifier + ADC): z of the sample σ within 4 (its standard error
    σ/√(2(N−1)) for Gaussian draws)."""
    net = nets[layout]
    c = _chain()
    total = 2e-6
    mean = net.point_currents(np.array(where[0]), np.array(where[1]), total) \
        + c.dark_current_a * net.shares.mean(axis=(1, 2))
    n = 20_000
    dn, _ = c.read(np.broadcast_to(mean, (n, 4)), seed=3)
    px, py = net.position_mm(dn * c.lsb_a)
    expect = position_sigma_mm(net, c, mean)
    for ax, p in enumerate((px, py)):
        s = float(np.std(p, ddof=1))
        z = (s - expect[ax]) / (expect[ax] / math.sqrt(2 * (n - 1)))
        assert abs(z) < 4.0, (ax, s, expect[ax], z)
    if where == (0.0, 0.0) and layout == "pincushion":
        assert expect[0] == pytest.approx(centre_sigma_mm(net, c, total), rel=1e-6)


def test_the_shot_noise_alone_gives_the_spec_form(nets):
    """With only shot noise (no R_ie noise, a fine ADC), σ_x at the centre is
    (L/2)/g · sqrt(2 q I B)/I: the SPEC §12 form with i_n² = 2 q I B."""
    net = nets["pincushion"]
    c = _chain(dark_current_a=0.0, interelectrode_ohm=1e12, voltage_noise_v_rthz=0.0,
               full_scale_a=0.5e-6, bits=16, adc_noise_lsb=0.0)
    total = 1e-6
    b = c.bandwidth_hz
    expect = L / 2 / net.gain * math.sqrt(2 * E_CHARGE_C * total * b) / total
    got = centre_sigma_mm(net, c, total)
    assert got == pytest.approx(expect, rel=0.02)  # the ADC's q²/12 and Johnson at 1 TΩ


def test_the_network_does_not_depend_on_the_grid():
    """The same layer on 32 and 64 nodes: the pin-cushion distortion at 80 % of the half-side
    agrees within 5 % (the border strip scales with the grid), and the edge-bar one too."""
    for layout in ("pincushion", "tetra-lateral"):
        coarse, fine = (ElectrodeNetwork.build(layout, n, L) for n in (32, 64))
        a, b = _distortion(coarse, 0.8)[1], _distortion(fine, 0.8)[1]
        assert a == pytest.approx(b, rel=0.05), (layout, a, b)
