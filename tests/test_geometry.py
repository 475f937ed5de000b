"""Regions with holes: a plate with an opening, a deposit with a tunnel."""

import numpy as np
import pytest

import exdem
from conftest import small_case


def test_a_region_with_a_hole_leaves_it_empty_and_keeps_the_mass():
    tunnel = [[0.3 + 0.1 * np.cos(a), 0.25 + 0.1 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)]
    region = {"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0, 0, 0.6, 0.5], "radius": 0.0125, "holes": [tunnel]}
    sim = exdem.Simulation(small_case(region=[region], model={"tributary_area": "cell"}))
    x = sim.position
    assert not np.any(np.hypot(x[:, 0] - 0.3, x[:, 1] - 0.25) < 0.1)
    # Cell areas cover the plate less the (polygonal) hole.
    hole_area = 0.5 * 24 * 0.1**2 * np.sin(2 * np.pi / 24)
    assert sim.area.sum() == pytest.approx(0.6 * 0.5 - hole_area, rel=1e-9)


def test_a_hole_outside_the_region_is_refused():
    region = {"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0, 0, 0.6, 0.5], "radius": 0.0125,
              "holes": [[[0.5, 0.4], [0.7, 0.4], [0.6, 0.45]]]}  # fmt: skip
    with pytest.raises(exdem.InputError, match=r"region\[block\]\.holes = 1 holes: holes\[0\]: vertex \[0\.7, 0\.4\] lies outside the outline"):
        exdem.Simulation(small_case(region=[region]))


def test_sizes_that_cannot_run_are_refused_before_any_memory_is_taken():
    member = {"name": "beam", "material": "rock", "points": [[0, 0], [1, 0]], "depth": 0.2, "rows": 1_000_000_000}
    # Estimated from the geometry before anything is built (tests/test_robustness.py has the rest).
    with pytest.raises(exdem.InputError, match=r"member\[beam\]\.rows = 1000000000: the model would have about .* elements .*more than the 2e6 elements exdem builds unless asked"):
        exdem.Simulation(small_case(member=[member], links={}, laws={"pore_springs": {"breakage": "none"}}))
    with pytest.raises(exdem.InputError, match=r"time\.safety = 5e-324: gives a step dt = 0e0 s, too small"):
        exdem.Simulation(small_case(time={"safety": 5e-324}))
    with pytest.raises(exdem.InputError, match=r"stage\[settle\]\.duration = 1e308: is .* steps .*at most 1e12 steps in a run"):
        exdem.Simulation(small_case(stage=[{"name": "settle", "duration": 1e308}]))
    many = [{"name": f"s{k}", "steps": 600_000_000_000} for k in range(2)]
    with pytest.raises(exdem.InputError, match=r"stage\[s1\]\.duration = 600000000000: the stages add up to 1200000000000 steps"):
        exdem.Simulation(small_case(stage=many))
