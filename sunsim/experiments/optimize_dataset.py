"""The ``sunsim optimize`` netCDF: one row per trial (and per final re-evaluation), CF
attributes, the settings and the score field as global attributes."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import xarray as xr

from sunsim import cf
from sunsim.description.loading import dumps
from sunsim.description.model import SensorDescription
from sunsim.experiments.optimize import SearchResult, TrialRecord
from sunsim.experiments.optimize_spec import PENALTY_DEG
from sunsim.experiments.study_metadata import coordinate_names, field_units


def _rows(records: list[TrialRecord], dim: str, names: dict[str, str]) -> dict[str, Any]:
    data: dict[str, Any] = {}
    pre, post = ("", "") if dim == "trial" else (f"{dim}_", f"_{dim}")
    for path, name in names.items():
        data[name + post] = ((dim,), np.array([float(t.values.get(path, np.nan)) for t in records]),
                      cf.variable_attrs(path, field_units(path) or "1",
                                        f"scene field {path}, as drawn"))
    data[f"{pre}objective_deg"] = ((dim,), np.array([t.objective_deg for t in records]), {
        "long_name": "3σ angle error over the score field (min over algorithms); NaN when "
                     "infeasible", "units": "degree"})
    data[f"{pre}objective_error_deg"] = ((dim,), np.array([t.error_deg for t in records]), {
        "long_name": "statistical error of the 3σ: 3σ/sqrt(2·grid²·repeats)", "units": "degree"})
    data[f"{pre}feasible"] = ((dim,), np.array([int(t.feasible) for t in records], np.int8), {
        **cf.flag_attrs([0, 1], ["infeasible", "feasible"],
                        "covers the score field and meets every constraint")})
    data[f"{pre}state"] = ((dim,), np.array([t.state for t in records], dtype=str),
                            {"long_name": "Optuna trial state"})
    data[f"{pre}reason"] = ((dim,), np.array([t.reason for t in records], dtype=str),
                             {"long_name": "why the trial is infeasible ('' if feasible)"})
    data[f"{pre}point_key"] = ((dim,), np.array([t.key for t in records], dtype=str),
                                {"long_name": "provenance key of the point file"})
    return data


def search_dataset(result: SearchResult, desc: SensorDescription) -> xr.Dataset:
    """The trials along ``trial`` (``objective_deg``, ``feasible``, ...) and the final
    re-evaluations along ``final`` (``final_objective_deg``, ...); the varied fields by their
    coordinate names (:func:`coordinate_names`), suffixed ``_final`` along ``final``."""
    s = result.settings
    names = coordinate_names(list(s.paths))
    data = {**_rows(result.trials, "trial", names), **_rows(result.finals, "final", names)}
    coords = {"trial": ("trial", [t.number for t in result.trials],
                        cf.variable_attrs("trial number", "1")),
              "final": ("final", [t.number for t in result.finals],
                        cf.variable_attrs("trial number of the re-evaluated design", "1"))}
    if result.importances:
        coords["parameter"] = ("parameter", list(result.importances),
                               {"long_name": "varied scene field (coordinate name)"})
        data["importance"] = (("parameter",), list(result.importances.values()),
                              {"long_name": "PED-ANOVA parameter importance", "units": "1"})
    best = result.best
    attrs = {
        **cf.global_attrs(title=f"{desc.name}: design search"),
        "scene": desc.name, "scene_toml": dumps(desc),
        "score_field_deg": result.score_field_deg, "study_name": result.study_name,
        "storage": result.storage, "sampler": f"TPE (seed {s.options.seed})",
        "trials_requested": s.trials, "top": s.top,
        "ranges": json.dumps({r.path: [r.low, r.high, "int" if r.integer else "float"]
                              for r in s.ranges}),
        "constraints": json.dumps([c.text for c in s.constraints]),
        "algorithm": s.algorithm or "min over algorithms",
        "settings": json.dumps(s.options.model_dump(mode="json"), sort_keys=True),
        "final_settings": json.dumps(s.final_options().model_dump(mode="json"), sort_keys=True),
        "infeasible_convention": f"infeasible trials are told the penalty {PENALTY_DEG:g}° "
                                 "(objective NaN here, feasible 0) and never chosen as best",
        "importance_note": result.importance_note,
    }
    if best is not None:
        attrs.update({"best_trial": best.number, "best_objective_deg": best.objective_deg,
                      "best_design": json.dumps(best.values)})
    if result.distinguishable is not None:
        attrs["best_distinguishable"] = int(result.distinguishable)
    return xr.Dataset(data, coords=coords, attrs=attrs)
