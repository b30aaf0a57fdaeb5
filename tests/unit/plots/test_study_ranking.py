"""The study ranking (docs/accuracy.md §5): designs are ranked by their 3σ over the one field;
a design that does not cover it is listed, never ranked."""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from sunsim.plots.study_ranking import ranking_rows, ranking_table, ranking_tables


def study(three_sigma: dict[float, list[float]], covers: dict[float, int]) -> xr.Dataset:
    heights = sorted(three_sigma)
    algs = ["max-pixel", "threshold-centroid"]
    return xr.Dataset(
        {"three_sigma_deg": (("mask_height", "algorithm"),
                             np.array([three_sigma[h] for h in heights])),
         "valid_fraction": (("mask_height", "algorithm"), np.ones((len(heights), 2))),
         "covers_requirement": (("mask_height",), np.array([covers[h] for h in heights],
                                                           np.int8)),
         "geometric_field_deg": (("mask_height",), 45.0 - 2.0 * np.array(heights))},
        coords={"mask_height": heights, "algorithm": algs},
        attrs={"varied": json.dumps(["mask.height"]), "score_field_deg": 40.0,
               "settings": json.dumps({"requirement_fov_deg": 40.0}), "scene": "dss"})


def test_covering_designs_are_ranked_by_their_best_3sigma_and_the_rest_listed_last():
    nan = float("nan")
    ds = study({2.0: [0.30, 0.09], 3.0: [0.20, 0.05], 4.0: [0.25, 0.07], 5.0: [nan, nan]},
               {2.0: 1, 3.0: 1, 4.0: 1, 5.0: 0})
    rows = ranking_rows(ds)
    assert [r["values"]["mask_height"] for r in rows] == [3.0, 4.0, 2.0, 5.0]
    assert [r["algorithm"] for r in rows[:3]] == ["threshold-centroid"] * 3
    assert rows[-1]["covers"] is False
    table = ranking_table(ds)
    assert [row[0] for row in table.rows] == ["1", "2", "3", "–"]
    assert table.rows[-1][2] == "does not cover"
    assert "±40°" in table.title


def test_a_design_mode_study_has_no_ranking():
    ds = xr.Dataset({"geometric_fov_deg": (("mask_height",), [40.0])},
                    coords={"mask_height": [4.0]}, attrs={"varied": '["mask.height"]'})
    assert ranking_tables(ds) == []
