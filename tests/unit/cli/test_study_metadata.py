"""A study's netCDF carries CF metadata: identifier coordinate names with the dotted path in
``long_name``, units from the description model, and every setting that made it."""

import json

import numpy as np
import pytest
import xarray as xr

from sunsim.description import presets
from sunsim.errors import SunsimInputError
from sunsim.experiments import study_store as store
from sunsim.experiments.design_point import DEFAULT_EARTH
from sunsim.experiments.study_metadata import (
    VARIABLES,
    coordinate_name,
    coordinate_names,
    describe_study,
    field_units,
    study_attrs,
)


@pytest.mark.parametrize(("path", "units"), [
    ("mask.height", "mm"), ("mask.openings[0].width", "mm"), ("mask.size[0]", "mm"),
    ("detector[0].pitch_x", "mm"), ("filter.gap", "mm"), ("sun.alpha_deg", "degree"),
    ("earth.altitude_km", "km"), ("filter.refractive_index", "1"),
    ("filter.optical_density", "1"), ("detector[0].cols", "1"), ("mask.top_material", ""),
])
def test_field_units_come_from_the_description_model(path, units):
    assert field_units(path) == units


def test_coordinate_names_are_identifiers_and_distinct():
    assert coordinate_name("mask.openings[0].width") == "mask_openings_0_width"
    assert coordinate_name("mask.height").isidentifier()
    with pytest.raises(SunsimInputError, match="share the coordinate name"):
        coordinate_names(["mask.openings[0].width", "mask.openings_0.width"])


def test_an_assembled_study_is_fully_described(tmp_path):
    paths = ["mask.height", "mask.openings[0].width"]
    fields = coordinate_names(paths)
    asm = store.Assembler({paths[0]: [3.0, 4.0], paths[1]: [0.05]},
                          describe=lambda ds: describe_study(ds, fields))
    piece = xr.Dataset({name: (("axis",), np.ones(2)) for name in
                        ("peak_signal_dn", "stray_fraction", "geometric_fov_deg")}
                       | {"albedo_error_deg": (("algorithm",), np.zeros(1)),
                          "rms_error_deg": (("algorithm",), np.ones(1))},
                       coords={"algorithm": ["max-pixel"], "axis": ["alpha", "beta"]})
    asm.add({paths[0]: 3.0, paths[1]: 0.05}, piece)
    desc = presets.load("suparco-dss")
    settings = {"rays": 5000, "grid": 7, "step_deg": 3.0, "repeats": 2, "seed": 4,
                "albedo_rays": 100, "fov_deg": None, "earth": None, "mode": "accuracy"}
    asm.write(tmp_path / "s.nc", study_attrs(desc, paths, settings, DEFAULT_EARTH))
    with xr.open_dataset(tmp_path / "s.nc") as ds:
        for name, var in ds.data_vars.items():
            assert var.attrs["long_name"] == VARIABLES[name][0]
            assert var.attrs["units"], name
            assert var.attrs["definition"], name
        width = ds["mask_openings_0_width"]
        assert (width.attrs["long_name"], width.attrs["units"]) == (paths[1], "mm")
        assert ds["mask_height"].attrs["units"] == "mm"
        assert ds.attrs["Conventions"].startswith("CF-")
        for key in ("rays", "grid", "step_deg", "repeats", "seed", "albedo_rays"):
            assert ds.attrs[key] == settings[key]
        assert ds.attrs["scene"] == "suparco-dss"
        assert presets.load("suparco-dss").mask.height == pytest.approx(
            float(ds.attrs["scene_toml"].split("height = ")[1].split()[0]))
        assert json.loads(ds.attrs["default_earth"]) == DEFAULT_EARTH  # JSON floats round-trip
        assert ds.attrs["albedo_earth"] == "default_earth"  # the preset has no [earth]
        assert json.loads(ds.attrs["varied_coordinates"]) == fields
