"""Run outputs: ParaView files, histories, summary; an interrupted run keeps what it computed."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import exdem
from conftest import EXDEM, small_case


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    summary = exdem.run(small_case(), out, progress=False)
    return out, summary


def test_summary_has_the_run_facts(finished):
    out, summary = finished
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["status"] == "completed"
    for key in ("input_sha256", "dt", "dt_critical", "dt_cfl", "steps", "wall_time_s", "energy", "stages"):
        assert key in on_disk, key
    assert on_disk["steps"] == 400 and len(on_disk["input_sha256"]) == 64
    assert summary["elements"] == on_disk["elements"]


def test_vtk_series_opens_in_the_vtk_reader(finished):
    vtk = pytest.importorskip("vtk")
    out, summary = finished
    entries = ET.parse(out / "elements.pvd").getroot().findall(".//DataSet")
    assert len(entries) >= 2
    last = out / entries[-1].get("file")
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(last))
    reader.Update()
    poly = reader.GetOutput()
    assert poly.GetNumberOfPoints() == summary["elements"]
    from vtk.util.numpy_support import vtk_to_numpy

    radius = vtk_to_numpy(poly.GetPointData().GetArray("radius"))
    np.testing.assert_array_equal(radius, 0.025)
    final = np.genfromtxt(out / "elements_final.csv", delimiter=",", names=True)
    points = vtk_to_numpy(poly.GetPoints().GetData())
    np.testing.assert_array_equal(points[:, 0], final["x"])
    np.testing.assert_array_equal(points[:, 1], final["z"])
    for name in ("displacement", "velocity", "rotation", "material", "region"):
        assert poly.GetPointData().GetArray(name) is not None, name


def test_histories_are_complete(finished):
    out, _ = finished
    rows = list(csv.DictReader(open(out / "energy.csv")))
    assert rows[0]["time"] == "0" and float(rows[-1]["time"]) > 0
    top = list(csv.DictReader(open(out / "sensor_top.csv")))
    assert len(top) == len(rows)
    assert set(top[0]) == {"time", "ux", "uz", "vx", "vz", "ax", "az", "rot"}


def test_interrupted_run_keeps_valid_files(tmp_path):
    case = small_case(stage=[{"name": "long", "steps": 10_000_000}])
    path = tmp_path / "case.json"
    # A TOML file is the CLI's input: write the dict out as TOML by hand (flat enough here).
    path = tmp_path / "case.toml"
    # A history row every few steps, so that rows come at once whatever the machine's speed.
    path.write_text(_toml(case) + "\n[output]\nhistory_interval = 1e-3\n")
    out = tmp_path / "out"
    proc = subprocess.Popen([str(EXDEM), "run", str(path), "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Wait for some history, however slow the machine; a run that ends first fails the asserts below.
    while proc.poll() is None and not ((out / "energy.csv").exists() and (out / "energy.csv").stat().st_size > 2000):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    assert proc.returncode == 4, err
    assert "interrupted at step" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] > 0
    reader = csv.DictReader(open(out / "energy.csv"))
    rows = list(reader)
    # Every row whole: as many values as the header has columns, none missing.
    assert len(reader.fieldnames) == 15 and reader.fieldnames[-1] == "plastic_dissipated"
    assert len(rows) > 5 and all(len(r) == 15 and None not in r.values() for r in rows)
    for entry in ET.parse(out / "elements.pvd").getroot().findall(".//DataSet"):
        ET.parse(out / entry.get("file"))


def _toml(case):
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = []
    for key, v in case.items():
        if not isinstance(v, list):
            lines.append(f"{key} = {value(v)}")
    for key, v in case.items():
        if isinstance(v, list):
            for table in v:
                lines.append(f"[[{key}]]")
                lines.extend(f"{k} = {value(x)}" for k, x in table.items())
    return "\n".join(lines) + "\n"
