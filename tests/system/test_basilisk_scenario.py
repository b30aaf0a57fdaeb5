"""A real Basilisk scenario flies the sunsim sensor model (docs/basilisk.md): a 500 km circular
orbit propagated by Basilisk's ``spacecraft`` module, nadir pointing, its ``eclipse`` module,
one orbit. The sensor's error statistics and valid/eclipse pattern must agree with a direct
evaluation of the same SensorModel along sun directions the test computes itself."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Basilisk", reason="bsk not installed: pip install -e '.[basilisk]'")

from sunsim.frame import sun_vector_deg
from sunsim.model import SensorModel, write_model
from sunsim.physics.orbit import sun_position_km
from sunsim.sensors.reasons import Reason

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "docs" / "examples" / "basilisk_scenario.py"
SIGMA_DEG = 0.05
GRID = np.linspace(-40.0, 40.0, 9)


def _load_script():
    spec = importlib.util.spec_from_file_location("basilisk_scenario", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> SensorModel:
    """A synthetic model: no bias, σ = 0.05° on both axes, valid over ±40°."""
    path = tmp_path_factory.mktemp("model") / "model.nc"
    ab = ("alpha_deg", "beta_deg")
    zero, ones = np.zeros((9, 9)), np.ones((9, 9))
    units = {"units": "degree"}
    grid = {"bias_alpha_deg": (ab, zero, {"long_name": "bias α", **units}),
            "bias_beta_deg": (ab, zero, {"long_name": "bias β", **units}),
            "sigma_alpha_deg": (ab, SIGMA_DEG * ones, {"long_name": "σ α", **units}),
            "sigma_beta_deg": (ab, SIGMA_DEG * ones, {"long_name": "σ β", **units}),
            "valid_fraction": (ab, ones, {"long_name": "valid share", "units": "1"}),
            "reason": (ab, zero.astype(np.int8), {"long_name": "reason", "units": "1"})}
    write_model(path, grid, {"alpha_deg": GRID, "beta_deg": GRID}, {"scene": "synthetic"})
    return SensorModel.from_file(path)


@pytest.fixture(scope="module")
def flown(model):
    return _load_script().run(model, orbits=1.0, step_s=5.0, seed=11)


def _mrp_to_dcm(sigma: np.ndarray) -> np.ndarray:
    """C_BN from MRPs (Schaub & Junkins eq. 3.152), written here, not taken from Basilisk."""
    s2 = np.sum(sigma**2, axis=-1)[..., None, None]
    tilde = np.zeros((*sigma.shape[:-1], 3, 3))
    tilde[..., 0, 1], tilde[..., 0, 2] = -sigma[..., 2], sigma[..., 1]
    tilde[..., 1, 0], tilde[..., 1, 2] = sigma[..., 2], -sigma[..., 0]
    tilde[..., 2, 0], tilde[..., 2, 1] = -sigma[..., 1], sigma[..., 0]
    eye = np.broadcast_to(np.eye(3), tilde.shape)
    return eye + (8 * tilde @ tilde - 4 * (1 - s2) * tilde) / (1 + s2) ** 2


def _truth(out: dict) -> dict:
    """True sun directions in the sensor frame from the recorded states and DE421."""
    t = out["time_s"]
    r = np.asarray(out["r_BN_N"], float)
    dcm_BN = _mrp_to_dcm(np.asarray(out["sigma_BN"], float))
    to_sun = 1000.0 * sun_position_km(out["epoch"], t) - r
    sun_N = to_sun / np.linalg.norm(to_sun, axis=1, keepdims=True)
    sun_S = np.einsum("ij,njk,nk->ni", out["dcm_sensor_body"], dcm_BN, sun_N)
    zenith_B = np.einsum("njk,nk->nj", dcm_BN, r / np.linalg.norm(r, axis=1, keepdims=True))
    return {"sun_S": sun_S, "zenith_B": zenith_B}


def _angle_deg(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=1),
                                 np.sum(u * v, axis=1)))


def _expected_ms_deg2(sun_S: np.ndarray) -> np.ndarray:
    """Closed form of the mean-square angle error for noise σ on α and β independently:
    σ²(|∂ŝ/∂α|² + |∂ŝ/∂β|²), the derivatives of ŝ(α, β) by central differences."""
    a = np.degrees(np.arctan2(sun_S[:, 0], sun_S[:, 2]))
    b = np.degrees(np.arctan2(sun_S[:, 1], sun_S[:, 2]))
    h = 1e-4
    da = (sun_vector_deg(a + h, b) - sun_vector_deg(a - h, b)) / (2 * h)
    db = (sun_vector_deg(a, b + h) - sun_vector_deg(a, b - h)) / (2 * h)
    return SIGMA_DEG**2 * np.degrees(np.degrees(np.sum(da**2 + db**2, axis=1)))


def test_the_spacecraft_flies_one_nadir_pointing_orbit_with_an_eclipse(flown):
    t = flown["time_s"]
    assert t[-1] == pytest.approx(flown["period_s"], abs=5.0)
    altitude = np.linalg.norm(flown["r_BN_N"], axis=1) / 1000.0 - 6378.1366
    np.testing.assert_allclose(altitude, 500.0, atol=0.5)
    truth = _truth(flown)
    # Nadir pointing: the zenith stays on the body's +x axis (torque-free spin at orbit rate).
    assert np.max(_angle_deg(truth["zenith_B"], np.tile([1.0, 0.0, 0.0], (t.size, 1)))) < 0.1
    shadow = np.asarray(flown["shadow_factor"])
    assert 0.3 < np.mean(shadow < 0.5) < 0.45  # a 500 km orbit at beta 0: ~38 % in shadow


def test_sensor_matches_a_direct_evaluation_of_the_model(flown, model):
    h = flown["history"]
    truth = _truth(flown)
    # The module's true directions are the ones computed here, independently.
    assert np.max(_angle_deg(truth["sun_S"], h["sun_true_S"])) < 1e-6
    shadow = np.asarray(flown["shadow_factor"])
    direct = model.measure(truth["sun_S"], rng=np.random.default_rng(2024))
    in_field = direct.valid
    lit = shadow >= 0.5
    # Valid exactly where the Sun is in the field and not eclipsed; dark in the shadow.
    np.testing.assert_array_equal(h["valid"], in_field & lit)
    assert np.sum(in_field & ~lit) >= 5
    assert np.sum(in_field & lit) >= 40
    assert np.all(h["reason"][in_field & ~lit] == Reason.DARK)
    assert np.all(h["reason"][~in_field] == direct.reason[~in_field])
    # vehSunPntBdy: the measured vector in the body frame, zero when invalid.
    out_B = np.asarray(flown["vehSunPntBdy"])
    np.testing.assert_allclose(np.linalg.norm(out_B[h["valid"]], axis=1), 1.0, atol=1e-12)
    assert np.all(out_B[~h["valid"]] == 0.0)
    meas_S = out_B[h["valid"]] @ flown["dcm_sensor_body"].T
    # Error statistics over the valid steps: Basilisk, the direct evaluation, the closed form.
    use = h["valid"]
    n = int(use.sum())
    rms_bsk = np.sqrt(np.mean(_angle_deg(truth["sun_S"][use], meas_S) ** 2))
    rms_direct = np.sqrt(np.mean(_angle_deg(truth["sun_S"][use], direct.sun_vector[use]) ** 2))
    rms_expected = np.sqrt(np.mean(_expected_ms_deg2(truth["sun_S"][use])))
    tol = 3 * rms_expected / np.sqrt(2 * n)
    assert abs(rms_bsk - rms_expected) < tol, (rms_bsk, rms_expected, n)
    assert abs(rms_direct - rms_expected) < tol, (rms_direct, rms_expected, n)
    assert abs(rms_bsk - rms_direct) < np.sqrt(2) * tol


def test_docs_show_the_example_script_verbatim():
    text = (ROOT / "docs" / "basilisk.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert SCRIPT.read_text() in blocks
