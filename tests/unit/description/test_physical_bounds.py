"""Values no sensor in space can have are refused at load time, naming the field (issue 24 §4):
a limb law that is negative on the disk, an irradiance past any orbit, a tilt that is not a
mounting error, an exposure of 1e30 ms; and a NaN requirement on the command line."""

from __future__ import annotations

import pytest

from sunsim.description import presets
from sunsim.errors import SunsimInputError


@pytest.mark.parametrize(("update", "field"), [
    ({"sun.limb_coefficients": [5.0]}, "sun"),
    ({"sun.limb_darkening": "quadratic", "sun.limb_coefficients": [0.5, 0.9]}, "sun"),
    ({"sun.irradiance_w_m2": 1e308}, "sun.irradiance_w_m2"),
    ({"detector[0].tilt_deg": [90.0, 0.0]}, "detector[0].tilt_deg[0]"),
    ({"electronics.exposure_ms": 1e30}, "electronics.exposure_ms"),
])
def test_unphysical_values_are_refused_naming_the_field(update, field):
    with pytest.raises(SunsimInputError) as exc:
        presets.load("suparco-dss").with_updates(update)
    assert str(exc.value).startswith(f"{field}:")  # one line that names the field


def test_a_limb_law_that_stays_a_brightness_is_accepted():
    """u = 1 is the darkest linear law that stays >= 0 at the limb (I(0)/I(1) = 1 − u)."""
    desc = presets.load("suparco-dss").with_updates({"sun.limb_coefficients": [1.0]})
    assert desc.sun.limb_coefficients == (1.0,)


@pytest.mark.parametrize("value", ["nan", "inf", "-0.1"])
def test_a_tolerance_requirement_must_be_a_finite_positive_3sigma(value, run_cli):
    code, _, stderr = run_cli(["tolerance", "suparco-dss", "--requirement", value, "--dry-run"])
    assert code == 2
    assert "--requirement" in stderr
