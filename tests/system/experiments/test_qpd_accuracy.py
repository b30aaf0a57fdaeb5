"""QPD accuracy workflow on rendered frames over the full fine FOV (docs/horyu4.md §9)."""

import math

import numpy as np
import pytest

from sunsim.description import presets
from sunsim.errors import SunsimInputError
from sunsim.experiments.accuracy import run_accuracy
from sunsim.plots.qpd import write_qpd_outputs
from sunsim.sensors.qpd.accuracy import (
    METHODS,
    Photodiode,
    QPDGeometry,
    fine_fov_deg,
    qpd_fov_deg,
)
from sunsim.sensors.scoring import AccuracyConfig

SCENE = "horyu4-qpd-d1.0-h3.15"
CFG = AccuracyConfig(rays=4000, grid=9, repeats=2, seed=5)
Z = 3.0


@pytest.fixture(scope="module")
def ds():
    return run_accuracy(presets.load(SCENE), CFG)


def _mse(ds, method):
    """Per-direction mean squared angle error over the renders (deg²)."""
    return (ds["error_deg"].sel(algorithm=method).values ** 2).mean(axis=0)


def _significantly_better(ds, better, worse):
    """Paired test over the FOV directions: mean(MSE_worse − MSE_better) > Z standard errors."""
    d = _mse(ds, worse) - _mse(ds, better)
    return d.mean() > Z * d.std(ddof=1) / math.sqrt(d.size), (d.mean(), d.std(ddof=1))


def test_dataset_layout(ds):
    n = CFG.grid**2
    assert list(ds["algorithm"].values) == list(METHODS)
    assert ds["error_deg"].dims == ("algorithm", "repeat", "case")
    assert ds["error_deg"].shape == (len(METHODS), CFG.repeats, n)
    assert ds["spot_est_mm"].dims == ("algorithm", "axis", "repeat", "case")
    assert list(ds["axis"].values) == ["x", "y"]
    assert ds["three_sigma_deg"].dims == ("algorithm",)
    np.testing.assert_allclose(ds["three_sigma_deg"], 3.0 * ds["rms_deg"])
    assert ds.attrs["kind"] == "qpd"
    assert ds.attrs["fov_deg"] == pytest.approx(qpd_fov_deg(QPDGeometry(3.15, 0.5, 1.45, 0.1)))


def test_truth_follows_the_pinhole_geometry(ds):
    """The spot moves opposite to the Sun: x = −h·tan α, y = −h·tan β."""
    x, y = ds["spot_true_mm"].values
    np.testing.assert_allclose(x, -3.15 * np.tan(np.radians(ds["alpha_true_deg"].values)))
    np.testing.assert_allclose(y, -3.15 * np.tan(np.radians(ds["beta_true_deg"].values)))


def test_every_direction_in_the_fine_region_is_measured_and_the_dark_frame_is_not(ds):
    assert np.all(ds["valid_fraction"].values == 1.0)
    assert not ds["dark_reported_valid"].values.any()


def test_poly7_beats_linear_over_the_full_fov(ds):
    for better, worse in (("poly7", "linear"), ("poly7+gap", "linear+gap")):
        ok, info = _significantly_better(ds, better, worse)
        assert ok, (better, worse, info)
    rms = ds["rms_deg"]
    assert float(rms.sel(algorithm="poly7")) < float(rms.sel(algorithm="linear"))


@pytest.fixture(scope="module")
def dead_gaps():
    """The same run with the light in the gaps simply lost (no carrier collection)."""
    from sunsim.sensors.qpd.accuracy import run_qpd_accuracy

    return run_qpd_accuracy(presets.load(SCENE), CFG, collection="off")


def test_gap_correction_reduces_the_error_with_0p1_mm_dead_gaps(dead_gaps):
    ds = dead_gaps
    assert ds.attrs["gap_mm"] == pytest.approx(0.1)
    for law in ("linear", "poly7"):
        ok, info = _significantly_better(ds, f"{law}+gap", law)
        assert ok, (law, info)
    # k_G makes U = (Σ + G)/cos(incidence) flatter, and it is a finite positive constant.
    k_g = float(ds["k_G"])
    assert 0.0 < k_g < math.inf
    u_raw, u_gap = ds["u_cv"].values
    assert u_gap < u_raw


def test_calibration_ratios_are_odd_and_monotone(ds):
    """The sweeps are symmetric about 0: c(−x) = −c(x) within the ray noise, increasing in x."""
    sigma_c = 1.0 / math.sqrt(CFG.rays)  # binomial bound on one rendered ratio (repeats share it)
    for corr in ("none", "gap"):
        for a in range(2):
            c = ds["cal_ratio"].sel(correction=corr).isel(axis=a).values
            x = ds["cal_spot_mm"].isel(axis=a).values
            order = np.argsort(x)
            assert np.all(np.diff(c[order]) > 0)
            assert np.max(np.abs(c + c[::-1])) < 5.0 * math.sqrt(2.0) * sigma_c


def test_zero_gaps_make_the_correction_an_identity():
    """No gap light to restore: k_G is infinite and the corrected laws equal the plain ones."""
    desc = presets.load(SCENE).with_updates({"detector[0].active_width": 1.55,
                                             "detector[0].active_height": 1.55})
    cfg = AccuracyConfig(rays=1000, grid=3, repeats=1, algorithms=("poly7", "poly7+gap"),
                         dark_check=False)
    out = run_accuracy(desc, cfg)
    assert math.isinf(float(out["k_G"]))
    np.testing.assert_allclose(out["error_deg"].sel(algorithm="poly7+gap"),
                               out["error_deg"].sel(algorithm="poly7"), rtol=1e-12)
    geom = QPDGeometry.from_scene(desc)
    assert geom.gap_mm == pytest.approx(0.0, abs=1e-12)
    assert fine_fov_deg(geom) == pytest.approx(math.degrees(math.atan(0.5 / 3.15)))


def test_photocurrent_shot_noise_is_poisson_like():
    """Without ADC rounding (huge bit depth), ADC and amplifier noise (a TIA at 0 K) the charge
    variance equals its mean (shot noise)."""
    diode = Photodiode(electrons_per_joule=1e18, integration_s=1e-3, dark_e_per_s=0.0,
                       read_noise_e=0.0, full_scale_e=2.0**40 - 1, bits=40, threshold=0.0,
                       adc_noise_lsb=0.0, temperature_k=0.0)
    power = np.full((20_000, 4), 1e-9)  # W → mean 1e6 e-
    dn, lit = diode.read(power, seed=1)
    mean = 1e-9 * 1e-3 * 1e18
    assert lit.all()
    assert abs(dn.mean() - mean) < 5 * math.sqrt(mean / dn.size)
    assert dn.var() / mean == pytest.approx(1.0, abs=5 * math.sqrt(2.0 / dn.size))


def test_unknown_method_is_an_input_error_before_rendering():
    with pytest.raises(SunsimInputError, match="--algorithm"):
        run_accuracy(presets.load(SCENE), AccuracyConfig(algorithms=("cubic",)))


def test_outputs_are_written(ds, tmp_path):
    paths = write_qpd_outputs(ds, tmp_path)
    assert {p.name for p in paths} == {"accuracy.nc", "error_vs_angle.png", "error_map.png",
                                       "calibration.png", "three_sigma_vs_field.png"}
    assert all(p.stat().st_size > 0 for p in paths)
