"""The pinhole fine sun sensor over a 2-D position-sensitive detector as a sensor kind (the
hooks are documented once on :class:`sunsim.sensors.registry.SensorKind`)."""

from __future__ import annotations

from dataclasses import replace

from sunsim.description.model import SensorDescription
from sunsim.sensors.psd.accuracy import (
    ALGORITHMS,
    plan_counts,
    run_psd_accuracy,
    select_algorithms,
)
from sunsim.sensors.psd.frames_readout import ElectrodeReadout
from sunsim.sensors.psd.part import PSDDevice
from sunsim.sensors.registry import AccuracyPlan, SensorKind
from sunsim.sensors.scoring import AccuracyConfig
from sunsim.sensors.settings import DerivedSettings, neutral_settings


def plan(desc: SensorDescription, cfg: AccuracyConfig) -> AccuracyPlan:
    """Each direction is rendered once; the noise repeats are electronics."""
    directions, renders = plan_counts(desc, cfg)
    return AccuracyPlan(directions, renders, renders * cfg.rays)


def check_algorithms(names: tuple[str, ...]) -> None:
    select_algorithms(names)


def default_field_deg(desc: SensorDescription) -> float:
    """atan((L/2 − r)/h): the whole spot on the active area."""
    return PSDDevice.from_scene(desc).fine_field_deg()


def derive_settings(desc: SensorDescription, optics: str = "auto") -> DerivedSettings:
    """Nothing of the firmware; the field is the spot field (a run's and a tolerance run's
    default, as a DSS's band field)."""
    return replace(neutral_settings(desc), field_deg=default_field_deg(desc))


class PSDSensor(SensorKind, kind="psd"):
    """Pinhole fine sun sensor over a 2-D lateral-effect photodiode (PSD)."""

    judged = ("poly2d", "pinhole")
    builtins = tuple(ALGORITHMS)
    run_accuracy = staticmethod(run_psd_accuracy)
    plan = staticmethod(plan)
    check_algorithms = staticmethod(check_algorithms)
    readout = ElectrodeReadout
    default_field_deg = staticmethod(default_field_deg)
    derive_settings = staticmethod(derive_settings)
