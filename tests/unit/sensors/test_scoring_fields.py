"""Scores over stated fields on hand-made error arrays (docs/accuracy.md §4): the 3σ against
the field radius, the required field, the usable FOV, and the refusal of a field beyond the
geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sunsim.description import presets
from sunsim.errors import SunsimInputError
from sunsim.sensors.dss.field import edge_angle_deg, geometric_field_deg
from sunsim.sensors.scoring import (
    AccuracyConfig,
    field_radius_deg,
    meets_requirement,
    resolve_field,
    score,
    sweep_angles_deg,
    three_sigma_curve,
    usable_fov_deg,
)

# A 5 x 5 grid at -20, -10, 0, 10, 20 deg: rings r = 0 (1 direction), 10 (8), 20 (16).
AXIS = np.array([-20.0, -10.0, 0.0, 10.0, 20.0])
A, B = (g.ravel() for g in np.meshgrid(AXIS, AXIS, indexing="ij"))
RADIUS = field_radius_deg(A, B)
RING_ERROR = {0.0: 0.1, 10.0: 0.2, 20.0: 0.4}


def ring_errors() -> np.ndarray:
    """One repeat: every direction's error is its ring's value."""
    return np.array([[RING_ERROR[float(r)] for r in RADIUS]])


def test_ring_counts_of_the_square_field():
    assert [int(np.sum(r == RADIUS)) for r in (0, 10, 20)] == [1, 8, 16]


def test_three_sigma_against_field_on_hand_made_errors():
    three, valid = three_sigma_curve(ring_errors(), RADIUS, np.array([0.0, 10.0, 20.0]))
    # by hand: 3·sqrt(mean of squares) of 1 × 0.1, then + 8 × 0.2, then + 16 × 0.4
    expect = [3 * 0.1, 3 * math.sqrt((0.01 + 8 * 0.04) / 9),
              3 * math.sqrt((0.01 + 8 * 0.04 + 16 * 0.16) / 25)]
    assert three == pytest.approx(expect, rel=1e-12)
    assert valid == pytest.approx([1.0, 1.0, 1.0])


def test_the_outer_ring_dominates_the_full_field_score():
    """The demo's trap: a bad outer ring lifts the whole-field 3σ many-fold over the inner."""
    err = ring_errors()
    err[0, RADIUS == 20.0] = 5.0
    inner = score(err, RADIUS, 0.5, field_deg=10.0)["three_sigma_deg"]
    whole = score(err, RADIUS, 0.5)["three_sigma_deg"]
    assert inner == pytest.approx(3 * math.sqrt((0.01 + 8 * 0.04) / 9))
    assert whole > 10 * inner


def test_invalid_frames_count_against_the_valid_share_of_their_field():
    err = np.tile(ring_errors(), (2, 1))  # two repeats
    err[1, RADIUS == 20.0] = np.nan        # the outer ring invalid in one repeat
    _three, valid = three_sigma_curve(err, RADIUS, np.array([10.0, 20.0]))
    assert valid == pytest.approx([1.0, (2 * 25 - 16) / (2 * 25)])
    s = score(err, RADIUS, 0.5, field_deg=10.0)
    assert s["valid_fraction"] == 1.0
    assert score(err, RADIUS, 0.5)["valid_fraction"] == pytest.approx(34 / 50)
    # every frame in a field invalid: NaN, never a number
    none = np.full_like(err, np.nan)
    assert math.isnan(three_sigma_curve(none, RADIUS, np.array([20.0]))[0][0])


def test_usable_fov_on_hand_made_flags():
    good = np.ones(RADIUS.size, bool)
    assert usable_fov_deg(RADIUS, good) == 20.0
    good[np.flatnonzero(RADIUS == 20.0)[3]] = False  # one outer direction fails
    assert usable_fov_deg(RADIUS, good) == 10.0
    good[RADIUS == 0.0] = False                      # the centre fails: nothing is usable
    assert usable_fov_deg(RADIUS, good) == 0.0


def test_requirement_is_met_or_not_and_nan_never_meets():
    cfg = AccuracyConfig(requirement_three_sigma_deg=0.1)
    assert list(meets_requirement(np.array([0.05, 0.1, 0.2, np.nan]), cfg)) == [1, 1, 0, 0]
    assert meets_requirement(np.array([0.05]), AccuracyConfig()) is None


def test_a_field_beyond_the_geometry_is_refused_naming_both_angles():
    with pytest.raises(SunsimInputError, match=r"±50°.*±38\.60°") as exc:
        resolve_field(AccuracyConfig(fov_deg=50.0), 38.6, 38.6)
    assert exc.value.field == "--fov"
    with pytest.raises(SunsimInputError) as exc:
        resolve_field(AccuracyConfig(requirement_fov_deg=40.0), 38.6, 38.6)
    assert exc.value.field == "--requirement-fov"
    field = resolve_field(AccuracyConfig(fov_deg=50.0, allow_beyond_geometry=True), 38.6, 30.0)
    assert field.beyond
    assert field.tested_deg == 50.0


def test_required_field_sets_the_tested_and_score_fields():
    field = resolve_field(AccuracyConfig(requirement_fov_deg=40.0), 44.6, 43.0)
    assert (field.tested_deg, field.score_deg) == (40.0, 40.0)
    wider = resolve_field(AccuracyConfig(fov_deg=44.0, requirement_fov_deg=40.0), 44.6, 43.0)
    assert (wider.tested_deg, wider.score_deg) == (44.0, 40.0)
    with pytest.raises(SunsimInputError, match="does not cover"):
        resolve_field(AccuracyConfig(fov_deg=30.0, requirement_fov_deg=40.0), 44.6, 43.0)


def test_calibration_sweep_reaches_the_field_edge():
    sweep = sweep_angles_deg(40.0, 3.0)
    assert sweep[0] == -40.0
    assert sweep[-1] == 40.0
    assert np.all(np.diff(sweep) > 0)
    assert np.all(np.diff(sweep) <= 3.0 + 1e-12)
    assert sweep_angles_deg(40.0, 4.0)[-1] == 40.0  # an exact multiple adds nothing
    assert sweep_angles_deg(40.0, 4.0).size == 21


@pytest.mark.parametrize(("h", "edge", "half", "tan_sun"),
                         [(3.99, 3.9936, 0.025, 0.00465), (5.0, 3.9936, 0.02, 0.0047),
                          (2.0, 3.9936, 0.05, 0.0)])
def test_edge_angle_solves_the_band_on_array_condition(h, edge, half, tan_sun):
    """At the edge angle the band's outer edge h·tan α + w/2 + h·tan θ☉/cos² α sits on the
    array's end; a tenth of a degree further it is past it."""
    alpha = math.radians(edge_angle_deg(h, edge, half, tan_sun))

    def outer(a: float) -> float:
        return h * math.tan(a) + half + h * tan_sun / math.cos(a) ** 2

    assert outer(alpha) == pytest.approx(edge, abs=1e-9)
    assert outer(alpha + math.radians(0.1)) > edge


def test_edge_angle_limits():
    """No slit width and no solar disk: the centre-projection FOV atan(e/h)."""
    assert edge_angle_deg(4.0, 4.0, 0.0, 0.0) == pytest.approx(45.0)
    assert edge_angle_deg(4.0, 0.01, 0.02, 0.0) == 0.0  # the band never fits


def test_dss_geometric_field_lies_inside_the_centre_projection():
    desc = presets.load("suparco-dss").with_updates({"mask.height": 5.0})
    centre = math.degrees(math.atan(1024 * 0.0078 / 2 / 5.0))
    field = geometric_field_deg(desc)
    assert centre - 1.0 < field < centre
