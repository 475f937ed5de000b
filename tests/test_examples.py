"""The examples' cases stay valid: each builds and takes a few steps."""

import importlib.util

import pytest

import exdem
from conftest import ROOT


@pytest.mark.parametrize("name, elements", [("granular_column", 1000), ("site_response", 800), ("notched_beam", 1900)])
def test_example_case_builds_and_steps(name, elements):
    sim = exdem.Simulation(ROOT / "examples" / name / "case.toml")
    first = sim.stages[0][0]
    sim.use_stage(first)
    sim.step(20)
    assert sim.n > elements and sim.time > 0


def test_portal_frame_cases_build_and_step():
    spec = importlib.util.spec_from_file_location("portal_frame", ROOT / "examples" / "portal_frame" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for loading in ("free", "push", "shake"):
        sim = exdem.Simulation(module.case(4, loading, 0.01))
        sim.step(10)
        assert sim.n > 100 and sim.bars is not None


def test_viaduct_case_builds_and_steps():
    spec = importlib.util.spec_from_file_location("viaduct", ROOT / "examples" / "double_deck_viaduct" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sim = exdem.Simulation(module.case(3, 5.0, 4.0, 1.0, 0.5))
    sim.step(10)
    assert sim.n > 300
