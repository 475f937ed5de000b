"""Python API: build from a dict, step, read and write state as numpy arrays."""

import numpy as np
import pytest

import exdem
from conftest import small_case


def test_dict_case_builds_and_arrays_have_the_right_shapes():
    sim = exdem.Simulation(small_case())
    n = sim.n
    assert n > 50
    assert sim.position.shape == (n, 2) and sim.velocity.shape == (n, 2)
    assert sim.radius.shape == (n,) and np.all(sim.radius == 0.025)
    # Cell areas fill the rectangle: total mass = rho * area * depth.
    assert sim.area.sum() == pytest.approx(0.5 * 0.3, rel=1e-9)
    assert sim.mass.sum() == pytest.approx(2000 * 0.5 * 0.3, rel=1e-9)
    assert set(sim.groups) == {"block", "top"}


def test_state_can_be_written_and_read_back():
    sim = exdem.Simulation(small_case())
    v = np.zeros((sim.n, 2))
    v[:, 0] = 0.01
    sim.velocity = v
    np.testing.assert_array_equal(sim.velocity, v)
    with pytest.raises(exdem.InputError, match=r"velocity shape"):
        sim.velocity = np.zeros((3, 2))
    bad = v.copy()
    bad[4, 1] = np.nan
    with pytest.raises(exdem.InputError, match=r"velocity\[4\]"):
        sim.velocity = bad


def test_free_fall_follows_gravity_before_any_contact():
    case = small_case(wall=[], stage=[{"name": "fall", "steps": 10}])
    sim = exdem.Simulation(case)
    steps = 200
    sim.step(steps)
    t = sim.time
    assert t == pytest.approx(steps * sim.dt)
    # Leapfrog is exact for constant acceleration.
    np.testing.assert_allclose(sim.displacement[:, 1], -0.5 * 9.81 * t * t, rtol=1e-9)
    # Lattice neighbours touch exactly; round-off overlaps of ~1e-17 m may push them sideways.
    assert np.abs(sim.displacement[:, 0]).max() < 1e-12


def test_energy_books_balance_in_a_damped_settling_run():
    sim = exdem.Simulation(small_case())
    e0 = sim.energy()["balance"]
    sim.run_stage("settle")
    e = sim.energy()
    assert e["contact_dissipated"] + e["damping_dissipated"] > 0
    scale = abs(e["gravity_potential"]) + e["contact_dissipated"]
    assert abs(e["balance"] - e0) < 1e-3 * scale


def test_critical_step_and_dt_setter():
    sim = exdem.Simulation(small_case())
    c = sim.critical_step()
    assert c["dt_critical"] > sim.dt > 0
    assert c["omega_power"] > 0 and c["dt_cfl"] > 0
    with pytest.raises(exdem.InputError, match="critical"):
        sim.dt = 10 * c["dt_critical"]


def test_instability_stops_with_step_time_and_element():
    sim = exdem.Simulation(small_case(wall=[]))
    v = np.zeros((sim.n, 2))
    v[7] = [1e6, 0.0]
    sim.velocity = v
    with pytest.raises(exdem.UnstableError, match=r"step 1 .*element 7"):
        sim.step(5)


def test_runs_are_reproducible():
    a, b = exdem.Simulation(small_case()), exdem.Simulation(small_case())
    a.step(300)
    b.step(300)
    np.testing.assert_array_equal(a.position, b.position)


def test_random_packing_is_reproducible_and_seed_dependent():
    region = {"name": "soil", "material": "rock", "packing": "random", "rectangle": [0, 0, 0.6, 0.4],
              "rmin": 0.01, "rmax": 0.02, "porosity": 0.25, "seed": 3}
    s1 = exdem.Simulation(small_case(region=[region], group=[], sensor=[]))
    s2 = exdem.Simulation(small_case(region=[region], group=[], sensor=[]))
    s3 = exdem.Simulation(small_case(region=[dict(region, seed=4)], group=[], sensor=[]))
    np.testing.assert_array_equal(s1.position, s2.position)
    assert s1.n != s3.n or not np.array_equal(s1.position, s3.position)
    porosity = 1 - np.sum(np.pi * s1.radius**2) / (0.6 * 0.4)
    assert porosity == pytest.approx(0.25, rel=0.02)


def test_gravity_stage_stops_on_the_unbalanced_force_ratio(tmp_path):
    stage = {"name": "gravity", "duration": 5.0, "local_damping": 0.7, "until_unbalanced": 1e-3}
    # Side walls confine the block: on its own a frictional hexagonal stack spreads and never settles.
    walls = [{"name": "floor", "from": [-1, 0], "to": [2, 0], "material": "rock"},
             {"name": "left", "from": [0, 0.001], "to": [0, 1], "material": "rock"},
             {"name": "right", "from": [0.5, 0.001], "to": [0.5, 1], "material": "rock"}]
    summary = exdem.run(small_case(stage=[stage], wall=walls), tmp_path, progress=False)
    report = summary["stages"][0]
    assert report["unbalanced_ratio"] < 1e-3
    full = int(round(5.0 / summary["dt"]))
    assert 0 < report["steps"] < full / 5, "the stage should end well before its duration"


def test_rayleigh_stage_and_bad_values():
    ok = exdem.Simulation(small_case(stage=[{"name": "s", "steps": 10, "rayleigh": {"ratio": 0.05, "frequencies": [100.0, 1000.0]}}]))
    ok.run_stage("s")
    # On stiff contacts, stiffness-proportional damping lowers the critical step: said, not ignored.
    with pytest.raises(exdem.InputError, match=r"stiffness damping lowers the critical step"):
        exdem.Simulation(small_case(stage=[{"name": "s", "steps": 10, "rayleigh": {"ratio": 0.05, "frequencies": [1.0, 20.0]}}]))
    with pytest.raises(exdem.InputError, match=r"stage\[s\]\.rayleigh\.frequencies"):
        exdem.Simulation(small_case(stage=[{"name": "s", "steps": 10, "rayleigh": {"ratio": 0.05, "frequencies": [5.0, 1.0]}}]))
    with pytest.raises(exdem.InputError, match=r"stage\[s\]\.rayleigh"):
        exdem.Simulation(small_case(stage=[{"name": "s", "steps": 10, "mass_damping": 1.0, "rayleigh": {"ratio": 0.05, "frequencies": [1.0, 2.0]}}]))


def test_absorbing_and_tie_inputs_are_checked():
    group = [{"name": "top", "region": "block", "box": [-1, 0.2, 2, 1]}, {"name": "left", "region": "block", "box": [-1, -1, 0.03, 1]}]
    with pytest.raises(exdem.InputError, match=r"absorbing\[0\]\.normal"):
        exdem.Simulation(small_case(group=group, absorbing=[{"group": "top", "normal": "up"}]))
    with pytest.raises(exdem.InputError, match=r"tie\[0\]\.b"):
        exdem.Simulation(small_case(group=group, tie=[{"a": "left", "b": "top"}]))
    sim = exdem.Simulation(small_case(group=group, absorbing=[{"group": "top", "normal": "+z"}]))
    sim.step(10)
    assert sim.energy()["radiated"] >= 0


RC_BEAM = """
[model]
plane = "stress"
depth = 0.3
gravity = [0, 0]
[[material]]
name = "concrete"
E = 3e10
nu = 0.2
rho = 2400
compressive_strength = 30e6
[[region]]
name = "beam"
material = "concrete"
packing = "hexagonal"
radius = 0.025
rectangle = [0, 0, 2, 0.3]
[links]
gap_tolerance = 0.01
[laws.elastic_wave]
[[bars]]
name = "rebar"
region = "beam"
axis = [[0, 0.15], [2, 0.15]]
depth = 0.3
cover = 0.04
longitudinal = { area = 6e-4, diameter = 0.016 }
[laws.bars]
yield_stress = 5e8
rupture_strain = 0.1
[[bc]]
group = "rebar.start"
kind = "fixed"
[[bc]]
group = "rebar.end"
kind = "velocity"
dofs = ["x"]
value = 0.01
[[stage]]
name = "pull"
steps = 200
"""


def test_embedded_bars_are_readable_as_arrays():
    sim = exdem.Simulation(RC_BEAM)
    sim.use_stage("pull")
    sim.step(200)
    bars = sim.bars
    n_nodes = len(sim.groups["rebar"])
    assert bars["segments"].shape == (n_nodes - 2, 2) and len(bars["force"]) == n_nodes - 2
    assert len(bars["slip"]) == n_nodes and set(bars["node"]) == set(sim.groups["rebar"])
    # Pulled at the end: the last segments are in tension, and the pulled ends slip.
    end = np.isin(bars["segments"][:, 1], sim.groups["rebar.end"])
    assert np.all(bars["force"][end] > 0) and np.all(bars["strain"][end] > 0)
    assert np.all(bars["state"] == 0)
    assert exdem.Simulation(RC_BEAM.replace("[[bars]]", "[[x]]").split("[[x]]")[0] + "[[stage]]\nname = \"s\"\nsteps = 1\n").bars is None
