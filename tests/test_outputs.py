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
from conftest import EXDEM, long_case, small_case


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
    case = long_case()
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


def test_rerun_into_a_used_folder_removes_the_old_results(tmp_path):
    exdem.run(small_case(stage=[{"name": "long", "steps": 800}], output={"frame_interval": 1e-9}), tmp_path, progress=False)
    (tmp_path / "notes.txt").write_text("mine")
    old_frames = len(list((tmp_path / "vtk").glob("frame_*.vtp")))
    exdem.run(small_case(sensor=[{"name": "other", "group": "top"}]), tmp_path, progress=False)
    frames = sorted(p.name for p in (tmp_path / "vtk").glob("frame_*.vtp"))
    listed = [e.get("file") for e in ET.parse(tmp_path / "elements.pvd").getroot().findall(".//DataSet")]
    assert old_frames > len(frames) and sorted(f.split("/")[-1] for f in listed) == frames
    assert not (tmp_path / "sensor_top.csv").exists() and (tmp_path / "sensor_other.csv").exists()
    assert (tmp_path / "notes.txt").read_text() == "mine"  # not ours: left alone


def test_summary_names_the_codes_and_reports_equilibrium(tmp_path):
    case = small_case(stage=[{"name": "settle", "steps": 128, "local_damping": 0.5, "until_unbalanced": 1e-9}, {"name": "rest", "steps": 64}])
    summary = exdem.run(case, tmp_path, progress=False)
    assert summary["codes"] == {"material": ["rock"], "region": ["block"], "stage": ["settle", "rest"]}
    assert summary["stages"][0]["equilibrium"] == "not reached" and summary["stages"][1]["equilibrium"] is None
    assert len(summary["warnings"]) == 1 and "settle" in summary["warnings"][0] and "not reached" in summary["warnings"][0]
    reached = exdem.run(small_case(stage=[{"name": "settle", "steps": 40_000, "local_damping": 0.7, "until_unbalanced": 1e-2}]), tmp_path / "b", progress=False)
    assert reached["stages"][0]["equilibrium"] == "reached" and reached["stages"][0]["steps"] < 40_000 and not reached["warnings"]


def test_cli_run_reports_stage_equilibrium(tmp_path):
    case = small_case(stage=[{"name": "settle", "steps": 128, "local_damping": 0.5, "until_unbalanced": 1e-9}])
    path = tmp_path / "case.toml"
    path.write_text(_toml(case))
    proc = subprocess.run([str(EXDEM), "run", str(path), "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "stage settle: until_unbalanced = 1e-09 not reached" in proc.stdout and "1 warning(s) above" in proc.stdout.splitlines()[-1]


def test_stage_displacement_starts_at_zero_in_each_stage(tmp_path):
    from exdem.post import read_frames

    case = small_case(stage=[{"name": "settle", "steps": 400, "local_damping": 0.5}, {"name": "push", "steps": 200}], output={"frame_interval": 1e-9})
    exdem.run(case, tmp_path, progress=False)
    frames = read_frames(tmp_path, fields=("displacement", "stage_displacement"))
    settle_end = 400 + 1  # frame 0 is the initial state
    _, _, at_end = frames[settle_end - 1]
    _, _, next_frame = frames[settle_end]
    np.testing.assert_allclose(frames[1][2]["stage_displacement"], frames[1][2]["displacement"])
    assert np.abs(at_end["displacement"]).max() > 1e-6
    # One step into the second stage the stage displacement is one step's motion, not the settlement.
    assert np.abs(next_frame["stage_displacement"]).max() < 0.02 * np.abs(at_end["displacement"]).max()


def test_gravity_ramp_keeps_the_energy_books(tmp_path):
    # An elastic column clamped at its base (vertical period ≈ 4H/c ≈ 17 ms).
    column = small_case(
        wall=[], links={}, laws={"elastic_wave": {"regions": ["block"]}},
        group=[{"name": "top", "region": "block", "box": [-1, 0.2, 2, 1]}, {"name": "base", "region": "block", "box": [-1, -1, 2, 0.03]}],
        bc=[{"group": "base", "kind": "fixed"}],
    )
    stage = {"name": "settle", "duration": 0.2}
    ramped = exdem.run({**column, "stage": [{**stage, "gravity_ramp": 0.1}]}, tmp_path, progress=False)
    rows = np.genfromtxt(tmp_path / "energy.csv", delimiter=",", names=True)
    ramp_top = np.genfromtxt(tmp_path / "sensor_top.csv", delimiter=",", names=True)["uz"]
    scale = np.abs(rows["gravity_potential"]).max()
    assert scale > 0 and np.abs(rows["balance_error"]).max() < 1e-3 * scale
    exdem.run({**column, "stage": [stage]}, tmp_path / "sudden", progress=False)
    sudden_top = np.genfromtxt(tmp_path / "sudden" / "sensor_top.csv", delimiter=",", names=True)["uz"]
    # Gravity applied at once overshoots to twice the static settlement; a ramp over six periods
    # sets the column down close to it.
    assert ramp_top.min() > 0.6 * sudden_top.min()
    assert ramped["stages"][0]["steps"] > 0


def test_breakage_held_off_during_a_stage(tmp_path):
    weak = small_case(
        material=[{"name": "rock", "E": 1e7, "nu": 0.25, "rho": 2000, "friction_angle": 30, "damping_ratio": 0.2, "tensile_strength": 1.0, "cohesion": 1.0}],
        links={}, laws={"pore_springs": {"regions": ["block"], "breakage": "brittle"}, "element_springs": {"linked_pairs": "skip"}},
        wall=[], bc=[{"group": "top", "kind": "velocity", "dofs": ["z"], "value": 0.05}],
    )
    held = exdem.run({**weak, "stage": [{"name": "pull", "steps": 400, "gravity": False, "breakage": False}]}, tmp_path / "held", progress=False)
    free = exdem.run({**weak, "stage": [{"name": "pull", "steps": 400, "gravity": False}]}, tmp_path / "free", progress=False)
    assert sum(free["broken_links"].values()) > 0 and sum(held["broken_links"].values()) == 0
