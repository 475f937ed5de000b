"""The examples' cases stay valid: each builds and takes a few steps."""

import importlib.util

import numpy as np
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
    from exdem import portal_frame

    for text in (portal_frame.case(4, "free", 0.01), portal_frame.case(4, "push", 0.01), portal_frame.shake_case(4, 0.01, 12.0, 2.0)):
        sim = exdem.Simulation(text)
        sim.step(10)
        assert sim.n > 100 and sim.bars is not None
    # Every longitudinal bar piece is found along its line; the rest are stirrup legs.
    along = portal_frame.longitudinal(sim)
    assert 0.2 < along.mean() < 0.5


def test_viaduct_case_builds_and_steps():
    spec = importlib.util.spec_from_file_location("viaduct", ROOT / "examples" / "double_deck_viaduct" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sim = exdem.Simulation(module.case(4, 9.81, 4.5, 1.0, 0.5))
    sim.step(10)
    assert sim.n > 2000 and sim.bars is not None
    # Each deck strip continues the frame's lattice: its bottom row is linked to the beam.
    frame = np.isin(sim.links, sim.groups["frame"])
    for deck in ("lower_deck", "upper_deck"):
        on_deck = np.isin(sim.links, sim.groups[deck])
        assert np.sum(on_deck.any(axis=1) & frame.any(axis=1)) > 50
