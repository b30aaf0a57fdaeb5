"""The pinhole fine sun sensor over a quadrant photodiode as a sensor kind (HORYU-IV; the hooks
are documented once on :class:`sunsim.sensors.registry.SensorKind`)."""

from __future__ import annotations

from typing import ClassVar

from sunsim.description.model import SensorDescription
from sunsim.sensors.qpd.accuracy import (
    METHODS,
    QPDGeometry,
    cal_angles_deg,
    fine_fov_deg,
    lut_axis_deg,
    qpd_fov_deg,
    run_qpd_accuracy,
    select_methods,
)
from sunsim.sensors.qpd.config import qpd_method
from sunsim.sensors.qpd.frames_readout import QuadrantReadout
from sunsim.sensors.qpd.geometry import fov_by_definition_deg
from sunsim.sensors.registry import AccuracyPlan, SensorKind
from sunsim.sensors.scoring import AccuracyConfig


def plan(desc: SensorDescription, cfg: AccuracyConfig) -> AccuracyPlan:
    """Each direction is rendered ``repeats`` times (fresh rays are the QPD's noise), plus the
    look-up table's grid when the ``lut`` method is asked for."""
    geom = QPDGeometry.from_scene(desc)
    fov = (cfg.fov_deg or cfg.requirement_fov_deg
           or fov_by_definition_deg(geom, qpd_method(cfg.method).fov))
    sweep = cal_angles_deg(fov, cfg.step_deg).size
    methods = select_methods(cfg.algorithms)
    lut = (lut_axis_deg(cal_angles_deg(fov, cfg.step_deg), fine_fov_deg(geom)).size ** 2
           if "lut" in methods else 0)
    cases = cfg.random_cases or cfg.grid * cfg.grid
    directions = 2 * sweep + lut + cases + int(cfg.dark_check)
    renders = directions * cfg.repeats
    return AccuracyPlan(int(directions), int(renders), int(renders) * cfg.rays)


def check_algorithms(names: tuple[str, ...]) -> None:
    select_methods(names)


class QuadrantSensor(SensorKind, kind="qpd"):
    """Pinhole fine sun sensor over a quadrant photodiode."""

    judged = ("poly7+gap", None)
    builtins = tuple(METHODS)
    #: the configuration (docs/horyu4.md: sunsim's or the paper's published one) and the
    #: diode's carrier collection (its part's physics, dead-gap steps, or the plain 2 × 2)
    options: ClassVar[dict[str, tuple[str, ...]]] = {
        "method": ("sunsim", "published"), "collection": ("physics", "step", "off")}
    run_accuracy = staticmethod(run_qpd_accuracy)
    plan = staticmethod(plan)
    check_algorithms = staticmethod(check_algorithms)
    readout = QuadrantReadout

    @staticmethod
    def default_field_deg(desc: SensorDescription) -> float:
        return qpd_fov_deg(QPDGeometry.from_scene(desc))
