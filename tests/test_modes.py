"""exdem modes: the eigen-solution of the linearised model against a free vibration of the same
model, and the files it writes."""

import csv
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import exdem
from exdem.modes import modes

# An elastic-wave cantilever 2 m × 0.2 m, clamped at its base row.
CANTILEVER = """
[model]
plane = "stress"
depth = 0.2
gravity = [0, 0]
[[material]]
name = "c"
E = 3e10
nu = 0.2
rho = 2400
[[region]]
name = "beam"
material = "c"
packing = "hexagonal"
radius = 0.025
rectangle = [0, 0, 0.2, 2.0]
[links]
gap_tolerance = 0.01
[laws.elastic_wave]
[[group]]
name = "base"
region = "beam"
box = [-1, -1, 1, 0.03]
[[bc]]
group = "base"
kind = "fixed"
[[stage]]
name = "free"
duration = 0.2
"""


def test_first_period_matches_a_free_vibration_of_the_same_model():
    r = modes(CANTILEVER, count=3)
    assert np.all(np.diff(r["period_s"]) < 0)
    # Euler–Bernoulli: T1 = 2π/1.875² √(m L⁴/EI) = 0.0350 s; the lattice beam is within a few %.
    assert abs(r["period_s"][0] / 0.0350 - 1) < 0.05
    sim = exdem.Simulation(CANTILEVER)
    steps = sim.use_stage("free")
    v = sim.velocity
    v[:, 0] = 0.01 * r["shape"][0][:, 0]
    sim.velocity = v
    top = int(np.argmax(sim.reference[:, 1]))
    t, u = [], []
    for _ in range(400):
        sim.step(max(steps // 400, 1))
        t.append(sim.time)
        u.append(sim.displacement[top, 0])
    t, u = np.array(t), np.array(u)
    up = np.nonzero((u[:-1] < 0) & (u[1:] >= 0))[0]
    crossings = t[up] - u[up] * (t[up + 1] - t[up]) / (u[up + 1] - u[up])
    assert abs(np.mean(np.diff(crossings)) / r["period_s"][0] - 1) < 2e-3


def test_cli_writes_periods_and_mode_shapes(tmp_path, cli):
    case = tmp_path / "cantilever.toml"
    case.write_text(CANTILEVER)
    r = cli("modes", case, "--count", "2", "--out", tmp_path / "modes")
    assert r.returncode == 0, r.stderr
    assert "mode 1: T = " in r.stdout
    rows = list(csv.DictReader(open(tmp_path / "modes" / "modes.csv")))
    assert [row["mode"] for row in rows] == ["1", "2"] and float(rows[0]["period_s"]) > float(rows[1]["period_s"])
    names = [a.get("Name") for a in ET.parse(tmp_path / "modes" / "modes.vtp").getroot().iter("DataArray")]
    assert "mode_1" in names and "mode_2" in names


def test_bad_count_is_a_one_line_error(cli, tmp_path):
    case = tmp_path / "cantilever.toml"
    case.write_text(CANTILEVER)
    r = cli("modes", case, "--count", "0")
    assert r.returncode == 2 and r.stderr.startswith("exdem: error: modes count = 0")
    with pytest.raises(exdem.InputError):
        modes(CANTILEVER, count=10**6)
