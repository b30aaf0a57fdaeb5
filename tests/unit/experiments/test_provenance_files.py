"""Provenance covers every file a run reads (issue 24, item 3): a study point, a tolerance
unit or a mission keyed with a CSV table changes key when the file's bytes change, and not
when they do not (same bytes written again, a new modification time)."""

import os
import tomllib
from pathlib import Path

import pytest

from sunsim.description import presets
from sunsim.description.files import (
    content_hashes,
    mission_files,
    referenced_files,
    scene_file_hashes,
)
from sunsim.description.loading import load, loads
from sunsim.description.mission import parse_mission
from sunsim.description.presets import missions
from sunsim.experiments import study_store
from sunsim.experiments.mission import settings_key

SETTINGS = {"rays": 1000, "grid": 3}


def _glass_csv(path: Path) -> Path:
    """A flat relative-density table as a CSV file."""
    path.write_text("wavelength_nm,density\n400,1\n546,1\n700,1\n1100,1\n")
    return path


def _scene_with_glass(csv: Path):
    text = presets.text("suparco-dss").replace('glass = "schott-ng9"', f'glass = "{csv}"', 1)
    assert str(csv) in text
    return loads(text)


def _key(desc) -> str:
    return study_store.key_of(study_store.provenance(desc, SETTINGS, 0))


def test_referenced_files_lists_the_csv_tables_and_cad_parts(tmp_path):
    csv = _glass_csv(tmp_path / "glass.csv")
    desc = _scene_with_glass(csv)
    assert referenced_files(desc) == [("filter.glass", csv)]
    assert referenced_files(load("suparco-dss")) == []  # built-in tables are no files
    assert scene_file_hashes(desc)["filter.glass"] == content_hashes(
        [("x", csv)])["x"]


def test_a_study_point_changes_key_when_its_glass_csv_changes(tmp_path):
    csv = _glass_csv(tmp_path / "glass.csv")
    desc = _scene_with_glass(csv)
    first = _key(desc)
    record = study_store.provenance(desc, SETTINGS, 0)
    assert set(record["files_sha256"]) == {"filter.glass"}

    # the same bytes again (a new modification time): the same key
    data = csv.read_bytes()
    csv.write_bytes(data)
    os.utime(csv, ns=(1, 1))
    assert _key(desc) == first

    # the bytes edited in place (same size, same modification time): a new key
    edited = data.replace(b"546,1", b"546,2")
    assert len(edited) == len(data)
    assert edited != data
    stamp = csv.stat().st_mtime_ns
    csv.write_bytes(edited)
    os.utime(csv, ns=(stamp, stamp))
    assert _key(desc) != first

    # and back: the old key again
    csv.write_bytes(data)
    assert _key(desc) == first


def test_a_scene_without_files_keeps_its_key_shape():
    record = study_store.provenance(load("suparco-dss"), SETTINGS, 0)
    assert "files_sha256" not in record


def test_a_missing_referenced_file_is_keyed_as_unreadable(tmp_path):
    csv = _glass_csv(tmp_path / "glass.csv")
    desc = _scene_with_glass(csv)
    csv.unlink()
    assert scene_file_hashes(desc)["filter.glass"].startswith("unreadable")


def _mission(tmp_path: Path, table: str | None = None, calibration: str | None = None):
    data = tomllib.loads(missions.text("chum-horizon-albedo"))
    data["environment"].pop("albedo_map", None)
    if table is not None:
        data["attitude"] = {"mode": "table", "table": table}
    if calibration is not None:
        data["sensors"][0]["calibration"] = calibration
    m = parse_mission(data)
    scenes = [load(s.scene) for s in m.sensors]
    return m, scenes


def _attitude_csv(path: Path, sign: float = 1.0) -> Path:
    path.write_text("t_s,qw,qx,qy,qz\n" + "".join(
        f"{t},{0.7071067811865476},{sign * 0.7071067811865476},0,0\n" for t in (0, 6000)))
    return path


def test_a_mission_changes_key_when_its_attitude_table_changes(tmp_path):
    csv = _attitude_csv(tmp_path / "attitude.csv")
    m, scenes = _mission(tmp_path, table="attitude.csv")
    assert mission_files(m, tmp_path) == [("attitude.table", tmp_path / "attitude.csv")]
    first = settings_key(m, scenes, None, tmp_path)
    assert settings_key(m, scenes, None, tmp_path) == first
    _attitude_csv(csv, sign=-1.0)
    assert settings_key(m, scenes, None, tmp_path) != first
    _attitude_csv(csv)
    assert settings_key(m, scenes, None, tmp_path) == first


def test_a_mission_changes_key_when_its_calibration_file_changes(tmp_path):
    cal = tmp_path / "cal.toml"
    cal.write_text("# one\n")
    m, scenes = _mission(tmp_path, calibration="cal.toml")
    assert mission_files(m, tmp_path) == [(f"sensors.{m.sensors[0].name}.calibration", cal)]
    first = settings_key(m, scenes, None, tmp_path)
    cal.write_text("# two\n")
    assert settings_key(m, scenes, None, tmp_path) != first


def test_a_mission_without_files_keeps_its_key():
    m, scenes = _mission(Path("."))
    assert mission_files(m, None) == []
    assert settings_key(m, scenes, None) == settings_key(m, scenes, None, Path("/elsewhere"))


@pytest.mark.parametrize("field", ["sun.spectrum", "detector[0].part"])
def test_other_spectral_tables_enter_the_key(tmp_path, field):
    """Solar spectra and responsivity CSVs are referenced files as well."""
    csv = tmp_path / "table.csv"
    csv.write_text("wavelength_nm,value\n300,1\n546,1\n1100,1\n")
    desc = load("suparco-dss").with_updates({field: str(csv)})
    assert (field, csv) in referenced_files(desc)
    first = _key(desc)
    csv.write_text("wavelength_nm,value\n300,1\n546,2\n1100,1\n")
    assert _key(desc) != first
