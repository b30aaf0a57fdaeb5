"""The field flags of `sunsim accuracy` and `sunsim study` (docs/accuracy.md §5): a field beyond
the geometry is refused in one line naming both angles, before any work, --dry-run included;
--allow-beyond-geometry and --requirement-fov say what they do; --set changes the design."""

from __future__ import annotations

import math

import pytest


@pytest.mark.parametrize("extra", [[], ["--dry-run"]])
def test_fov_beyond_the_geometry_is_refused_naming_both_angles(extra, run_cli, tmp_path):
    out = tmp_path / "out"
    code, _stdout, stderr = run_cli(["accuracy", "suparco-dss", "--set", "mask.height=5",
                                    "--fov", "50", "-o", str(out), *extra])
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1
    assert "Traceback" not in stderr
    # the geometric field of h = 5 mm: below the centre projection atan(3.9936/5) = 38.6°
    assert "--fov" in lines[0]
    assert "±50°" in lines[0]
    centre = math.degrees(math.atan(1024 * 0.0078 / 2 / 5.0))
    quoted = float(lines[0].split("geometric field ±")[1].split("°")[0])
    assert centre - 1.0 < quoted < centre
    assert not out.exists()


def test_a_requirement_beyond_the_geometry_names_its_flag(run_cli):
    code, _, stderr = run_cli(["accuracy", "suparco-dss", "--requirement-fov", "60",
                               "--dry-run"])
    assert code == 2
    assert "--requirement-fov" in stderr


def test_dry_run_states_the_fields(run_cli):
    code, stdout, _ = run_cli(["accuracy", "suparco-dss", "--set", "mask.height=5", "--fov",
                               "50", "--allow-beyond-geometry", "--dry-run"])
    assert code == 0
    text = " ".join(stdout.split())  # the console wraps long lines
    assert "beyond the geometry" in text
    assert "count as invalid" in text
    code, stdout, _ = run_cli(["accuracy", "suparco-dss", "--requirement-fov", "40",
                               "--dry-run"])
    assert code == 0
    assert "required field ±40°" in stdout


def test_a_bad_set_names_the_path(run_cli):
    code, _, stderr = run_cli(["accuracy", "suparco-dss", "--set", "mask.heigt=5",
                               "--dry-run"])
    assert code == 2
    assert "--set mask.heigt" in stderr
    assert "height" in stderr


def test_study_dry_run_lists_the_points_that_do_not_cover(run_cli, tmp_path):
    code, stdout, _ = run_cli(["study", "suparco-dss", "--vary", "mask.height=2:8:7",
                               "--requirement-fov", "40", "--dry-run",
                               "-o", str(tmp_path / "s.nc")])
    assert code == 0
    text = " ".join(stdout.split())
    assert "scored over the field ±40°" in text
    # h·tan 40° + band half-width must stay within 3.99 mm: heights 2, 3, 4 cover, 5–8 do not
    assert "4 point(s) do not cover it" in text
    for h in (5, 6, 7, 8):
        assert f"mask.height={h}" in text
    assert "mask.height=4;" not in text
    assert not (tmp_path / "s.nc").exists()


def test_kind_options_reach_the_cli_and_other_kinds_refuse_them(run_cli):
    """The QPD's configuration is a kind option: published runs; a value it does not take, or
    a kind that has no such option, is one line naming the flag."""
    code, stdout, _ = run_cli(["accuracy", "horyu4-qpd-d1.0-h1.73", "--method", "published",
                               "--collection", "step", "--dry-run"])
    assert code == 0
    assert "sun directions" in stdout
    code, _, stderr = run_cli(["accuracy", "horyu4-qpd-d1.0-h1.73", "--method", "nope",
                               "--dry-run"])
    assert code == 2
    assert "--method" in stderr
    assert "published" in stderr
    code, _, stderr = run_cli(["accuracy", "suparco-dss", "--collection", "off", "--dry-run"])
    assert code == 2
    assert "--collection" in stderr
    assert "no collection option" in stderr


def test_a_set_value_the_scene_refuses_names_the_scene_field(run_cli):
    code, _, stderr = run_cli(["accuracy", "suparco-dss", "--set", "mask.height=-1", "--dry-run"])
    assert code == 2
    assert stderr.strip().startswith("sunsim: error: --set: mask.height:")
