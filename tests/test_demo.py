"""The default demo (examples/site_response): a shortened run of its case, with both the soil's and
the frame's laws at work and every output written."""

import json
import tomllib

import numpy as np

import exdem
from conftest import ROOT
from exdem.post import post, read_sensor

CASE = ROOT / "examples" / "site_response" / "case.toml"


def short_case(gravity_steps=100, shaking_steps=300):
    case = tomllib.loads(CASE.read_text(encoding="utf-8"))
    gravity, shaking = case["stage"]
    gravity.pop("duration")
    shaking.pop("duration")
    gravity["steps"], shaking["steps"] = gravity_steps, shaking_steps
    # The record from the first step of the shaking stage, so the short run feels it.
    case["absorbing"][0]["input_x_motion"]["delay"] = 0.0
    case["output"] = {"frame_interval": 1e-3, "history_interval": 1e-4}
    return case


def nudged_force(sim, element, push=1e-3):
    """x force on an element pushed sideways by `push` (m) from where it is, all else still."""
    position = sim.position
    position[element, 0] += push
    sim.position = position
    sim.step(1)
    return sim.force[element, 0]


def test_soil_and_frame_laws_both_act_and_stay_in_their_own_regions():
    sim = exdem.Simulation(short_case())
    groups = sim.groups
    soil = np.concatenate([groups[name] for name in ("gravel", "clay", "clay_west", "clay_east")])
    concrete = groups["frame"]
    continuum = sim.element_fields()["continuum"] > 0.5
    # The elastic-wave law covers soil and concrete; the bar nodes are the bar law's alone.
    assert continuum[soil].all() and continuum[concrete].all() and continuum.sum() == len(soil) + len(concrete)
    assert len(sim.bars["segments"]) > 0
    sim.use_stage("gravity")
    sim.step(1)
    weight = sim.mass * 9.81
    # A beam element of the middle row (no bar, no contact) and a soil element at mid-depth.
    beam = groups["beam"]
    z = sim.reference[beam, 1]
    middle = beam[np.abs(z - np.median(z)) < 1e-6]
    frame_element = middle[np.argmin(np.abs(sim.reference[middle, 0] - 20.0))]
    soil_element = soil[np.argmin(np.linalg.norm(sim.reference[soil] - [20.0, 7.0], axis=1))]
    for element, factor in ((frame_element, 100.0), (soil_element, 3.0)):
        force = nudged_force(sim, element)
        assert force < -factor * weight[element], f"element {element}: restoring force {force} N, weight {weight[element]} N"


def test_a_short_demo_run_writes_its_outputs(tmp_path):
    summary = exdem.run(short_case(), tmp_path, progress=False)
    assert summary["status"] == "completed"
    for name in ("energy.csv", "summary.json", "elements.pvd", "links_final.csv", "elements_final.csv"):
        assert (tmp_path / name).is_file(), name
    for sensor in ("surface", "interface", "base", "footing", "beam"):
        s = read_sensor(tmp_path / f"sensor_{sensor}.csv")
        assert len(s["time"]) > 10 and np.isfinite(s["ux"]).all()
    # The base is driven: the free-field base moves during the short shaking stage.
    base = read_sensor(tmp_path / "sensor_base.csv")
    assert np.abs(base["vx"]).max() > 0
    written = post(tmp_path, tmp_path / "post", figures=False)
    names = {p.name for p in written}
    assert {"transfer_surface_base.csv", "drift_beam.csv", "spectra_beam.csv"} <= names
    # Links: the soil's, the concrete's, and the interface bonds from the frame to the clay only.
    links = np.genfromtxt(tmp_path / "links_final.csv", delimiter=",", names=True)
    sim = exdem.Simulation(short_case())
    member = lambda *names: np.isin(np.arange(sim.n), np.concatenate([sim.groups[g] for g in names]))  # noqa: E731
    frame, clay = member("frame"), member("clay")
    soil = member("gravel", "clay", "clay_west", "clay_east")
    i, j = links["i"].astype(int), links["j"].astype(int)
    across = soil[i] != soil[j]
    assert across.sum() > 10 and (clay[i] | clay[j])[across].all() and (frame[i] | frame[j])[across].all()
    assert (soil[i] & soil[j]).sum() > 1000 and (frame[i] & frame[j]).sum() > 300
    assert json.loads((tmp_path / "summary.json").read_text())["links"] == len(links)
