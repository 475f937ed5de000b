"""Free-field sides through the Python API: the case keys are checked and a gravity stage with
free-field sides reaches equilibrium (the columns' stress holds the sides)."""

import pytest

import exdem
from conftest import small_case

GROUPS = [
    {"name": "base", "region": "block", "box": [-1, -1, 2, 0.03]},
    {"name": "top", "region": "block", "box": [-1, 0.2, 2, 1]},
    {"name": "left", "region": "block", "box": [-1, -1, 0.03, 1]},
    {"name": "right", "region": "block", "box": [0.47, -1, 2, 1]},
]
SIDES = [{"group": "left", "normal": "-x"}, {"group": "right", "normal": "+x"}]


def section(**overrides):
    case = small_case(
        group=GROUPS,
        wall=[],
        laws={"elastic_wave": {}},
        links={"gap_tolerance": 0.01},
        bc=[{"group": "base", "kind": "fixed"}],
        free_field=SIDES,
    )
    case.update(overrides)
    return case


def test_free_field_keys_are_checked():
    with pytest.raises(exdem.InputError, match=r"free_field\[0\]\.normal"):
        exdem.Simulation(section(free_field=[{"group": "left", "normal": "+z"}]))
    with pytest.raises(exdem.InputError, match=r"free_field\[1\]\.group"):
        exdem.Simulation(section(free_field=[SIDES[0], {"group": "nowhere", "normal": "+x"}]))
    # The side must reach the base: without a base condition its column has nothing to stand on.
    with pytest.raises(exdem.InputError, match=r"free_field\[0\]\.group.*lowest element"):
        exdem.Simulation(section(bc=[]))


def test_gravity_stage_with_free_field_sides_reaches_equilibrium(tmp_path):
    stage = {"name": "gravity", "duration": 2.0, "local_damping": 0.8, "until_unbalanced": 1e-4}
    summary = exdem.run(section(stage=[stage]), tmp_path, progress=False)
    report = summary["stages"][0]
    assert report["unbalanced_ratio"] < 1e-4
    assert report["steps"] < int(round(2.0 / summary["dt"])), "the stage should end before its duration"


def test_stiffness_damping_on_a_free_field_side_is_refused_and_kept_inside_it_runs():
    # In this section on an absorbing base (tests/test_checkpoint.py), after a gravity stage,
    # Rayleigh damping on every element (β = 7.2e-5 s) made the sides' vertical motion grow
    # fivefold every 100 steps, at any dt, until the run stopped unstable at step ~1100 (a defect
    # not yet understood); on the elements inside the sides it was stable.
    rayleigh = {"ratio": 0.05, "frequencies": [20.0, 200.0]}
    gravity = {"name": "gravity", "steps": 200, "local_damping": 0.5, "gravity_ramp": 0.002}
    shake = {"name": "shake", "steps": 3000}
    with pytest.raises(exdem.InputError, match=r"^stage\[shake\]\.rayleigh = stiffness damping on free-field side left: is unstable"):
        exdem.check(section(stage=[gravity, {**shake, "rayleigh": rayleigh}]))
    on_all = [{"regions": ["block"], "rayleigh": rayleigh}]
    with pytest.raises(exdem.InputError, match=r"^stage\[shake\]\.region_damping = stiffness damping on free-field side"):
        exdem.check(section(stage=[gravity, {**shake, "mass_damping": 11.4, "region_damping": on_all}]))
    inside = {"name": "inside", "region": "block", "box": [0.03, -1, 0.47, 1]}
    case = section(group=[*GROUPS, inside], stage=[gravity, {**shake, "mass_damping": 11.4, "region_damping": [{"regions": ["inside"], "rayleigh": rayleigh}]}])
    sim = exdem.Simulation(case)
    for stage in ("gravity", "shake"):
        sim.run_stage(stage)
    assert abs(sim.velocity).max() < 1e-3
