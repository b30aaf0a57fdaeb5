"""``sunsim budget``: the error budget's physical truths on tiny budgets.

The totals are the quadrature sum of the independent terms; an Earth of albedo 0 adds no error;
the Monte Carlo term falls as 1/√rays; a field beyond the geometry and --dry-run write nothing.
"""

import math

import numpy as np
import pytest

from sunsim.description.loading import load
from sunsim.experiments.budget import TOTAL_TERMS, BudgetSettings, run_budget

#: Tiny budget: the DSS presets' direct light is wave optics, the rays carry the stray light.
TINY = {"requirement_fov_deg": 30.0, "rays": 2_000, "grid": 3, "repeats": 2, "step_deg": 5.0}


@pytest.fixture(scope="module")
def dark_earth():
    """A budget with one as-built unit and a black Earth (albedo 0)."""
    return run_budget(load("suparco-dss"), BudgetSettings(**TINY, units=1, albedo=0.0,
                                                          requirement_three_sigma_deg=0.1))


@pytest.mark.slow
def test_total_is_the_quadrature_sum_of_the_independent_terms(dark_earth):
    ds = dark_earth.to_dataset()
    independent = [float(ds[f"{name}_deg"]) for name in
                   ("noise", "calibration", "albedo_typical", "stray", "tolerance")]
    assert all(math.isfinite(v) and v >= 0 for v in independent)
    assert float(ds["total_deg"]) == pytest.approx(math.sqrt(sum(v * v for v in independent)),
                                                   rel=1e-12)
    worst = [float(ds["albedo_worst_deg"]) if n == "albedo_typical" else float(ds[f"{n}_deg"])
             for n in TOTAL_TERMS]
    assert float(ds["worst_deg"]) == pytest.approx(math.sqrt(sum(v * v for v in worst)))
    assert float(ds["worst_deg"]) >= float(ds["total_deg"])
    # The Monte Carlo error is shown, not added; every term says how it was computed.
    assert ds["monte_carlo_deg"].attrs["in_total"] == 0
    for name in ds.data_vars:
        assert ds[name].attrs["units"] == "degree"
        assert ds[name].attrs["method"]
        assert ds[name].attrs["long_name"]
    assert "quadrature" in ds.attrs["rule"]
    assert "scene_toml" in ds.attrs
    # Terms of a working design: noise and the calibration residual are there, and below
    # the accuracy run's total 3σ (which holds them both, and the Monte Carlo error).
    assert 0 < float(ds["noise_deg"]) < ds.attrs["accuracy_three_sigma_deg"]
    assert float(ds["calibration_deg"]) <= ds.attrs["accuracy_three_sigma_deg"] * 1.5


@pytest.mark.slow
def test_a_black_earth_adds_no_albedo_error(dark_earth):
    assert dark_earth.term("albedo_typical").three_sigma_deg == 0.0
    assert dark_earth.term("albedo_worst").three_sigma_deg == 0.0


@pytest.mark.slow
def test_budget_outputs_are_written(dark_earth, tmp_path):
    from sunsim.plots.budget import budget_table, requirement_sentence, write_budget_plot

    ds = dark_earth.to_dataset()
    png = write_budget_plot(ds, tmp_path / "budget.png")
    assert png.stat().st_size > 1000
    table = budget_table(ds)
    assert [r[0] for r in table.rows][-2:] == ["total (quadrature)", "worst (worst albedo)"]
    shares = [float(r[2].rstrip("%")) for r in table.rows[:-2] if r[2].endswith("%")]
    assert sum(shares) == pytest.approx(100, abs=len(shares))  # rounding of each share
    assert "0.1°" in requirement_sentence(ds)


@pytest.mark.slow
def test_monte_carlo_term_falls_as_one_over_root_rays():
    desc = load("suparco-dss")
    mc = []
    for rays in (4_000, 16_000):
        # Geometric optics: the direct light is ray traced, so its ray noise dominates.
        settings = BudgetSettings(**{**TINY, "rays": rays, "grid": 4}, units=0,
                                  optics="geometric")
        mc.append(run_budget(desc, settings).term("monte_carlo").three_sigma_deg)
    assert mc[1] > 0
    ratio = mc[0] / mc[1]
    assert 1.3 < ratio < 4.0, ratio  # 2 for ×4 rays; the jackknife over 16 directions is rough


def test_a_field_beyond_the_geometry_is_refused_in_one_line(tmp_path, run_cli):
    out = tmp_path / "b"
    code, _, err = run_cli(["budget", "suparco-dss", "--requirement-fov", "60", "-o", str(out)])
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "--requirement-fov" in err
    assert "Traceback" not in err
    assert not out.exists()


def test_another_kind_is_refused_naming_kind(tmp_path, run_cli):
    out = tmp_path / "b"
    argv = ["budget", "horyu4-qpd-d1.5-h6.76", "--requirement-fov", "5", "-o", str(out)]
    code, _, err = run_cli(argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "kind" in err
    assert not out.exists()


def test_dry_run_writes_nothing(tmp_path, run_cli, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "b"
    code, text, _ = run_cli(["budget", "suparco-dss", "--requirement-fov", "40", "-o", str(out),
                          "--dry-run"])
    assert code == 0
    assert "would write" in text
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_budget_settings_defaults_are_small():
    s = BudgetSettings(requirement_fov_deg=40.0)
    assert (s.rays, s.grid, s.repeats, s.units, s.algorithm) == (
        20_000, 7, 3, 5, "threshold-centroid")
    assert np.isclose(s.altitude_km, 500.0)


@pytest.mark.slow
def test_the_command_writes_its_three_files_and_json(tmp_path, run_cli):
    import json

    import xarray as xr

    out = tmp_path / "b"
    code, text, _ = run_cli(["budget", "suparco-dss", "--requirement-fov", "30", "--rays", "2000",
                          "--grid", "3", "--repeats", "2", "--step", "5", "--units", "0",
                          "-o", str(out), "--json"])
    assert code == 0
    report = json.loads(text)
    assert {t["name"] for t in report["terms"]} >= {"noise", "calibration", "monte_carlo",
                                                   "albedo_typical", "albedo_worst", "stray",
                                                   "tolerance"}
    assert sorted(p.name for p in out.iterdir()) == ["budget.md", "budget.nc", "budget.png"]
    with xr.open_dataset(out / "budget.nc") as ds:
        assert float(ds["total_deg"]) == pytest.approx(report["total_deg"])
        assert ds["stray_deg"].attrs["method"]
    assert "| total (quadrature) |" in (out / "budget.md").read_text()
