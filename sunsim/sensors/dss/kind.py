"""The slit digital sun sensor as a sensor kind: two linear arrays behind two slits (the hooks
are documented once on :class:`sunsim.sensors.registry.SensorKind`)."""

from __future__ import annotations

import numpy as np

from sunsim.description.model import SensorDescription
from sunsim.electronics.line_array import ElectronicsModel
from sunsim.sensors.dss.accuracy import run_dss_accuracy
from sunsim.sensors.dss.algorithms import ALGORITHMS
from sunsim.sensors.dss.field import geometric_field_deg
from sunsim.sensors.dss.reasons import profile_reasons
from sunsim.sensors.dss.settings import derive_settings
from sunsim.sensors.plugins import load_plugin
from sunsim.sensors.readout import FrameReadout
from sunsim.sensors.registry import AccuracyPlan, SensorKind
from sunsim.sensors.scoring import AccuracyConfig, sweep_angles_deg, test_directions_deg


class LineArrayReadout(FrameReadout):
    """Line arrays: the firmware's band checks are the reason codes."""

    def reasons(self, dn: np.ndarray, model: ElectronicsModel) -> np.ndarray:
        return profile_reasons(dn, model)


def plan(desc: SensorDescription, cfg: AccuracyConfig) -> AccuracyPlan:
    """Each direction is rendered once; the noise repeats are electronics."""
    fov = (cfg.fov_deg or cfg.requirement_fov_deg or cfg.default_field_deg
           or geometric_field_deg(desc))
    cal = sweep_angles_deg(fov, cfg.step_deg)
    directions = 2 * cal.size + np.size(test_directions_deg(cfg, fov)[0]) + int(cfg.dark_check)
    return AccuracyPlan(int(directions), int(directions), int(directions) * cfg.rays)


def check_algorithms(names: tuple[str, ...]) -> None:
    """Built-in band algorithms and plug-ins load (unknown names raise)."""
    for name in names:
        load_plugin(name)


class SlitSensor(SensorKind, kind="dss"):
    """Slit digital sun sensor over two linear arrays (α and β)."""

    judged = ("max-pixel", "projected")
    builtins = tuple(ALGORITHMS)
    study_extras = True
    mission_frames = True
    budget = True
    run_accuracy = staticmethod(run_dss_accuracy)
    plan = staticmethod(plan)
    check_algorithms = staticmethod(check_algorithms)
    readout = LineArrayReadout
    geometric_field_deg = staticmethod(geometric_field_deg)
    derive_settings = staticmethod(derive_settings)
