"""Damping per region: Rayleigh or mass damping on named regions, relative to a base, and the
critical step of stiffness damping that acts on the soil only."""

import numpy as np
import pytest

import exdem
from exdem import InputError


def _two_blocks(stage, **overrides):
    """A stiff block (concrete) and a soft one (soil), apart, each clamped at its base row."""
    case = {
        "model": {"gravity": [0.0, 0.0]},
        "material": [{"name": "concrete", "E": 2.5e10, "nu": 0.2, "rho": 2400, "friction_angle": 35},
                     {"name": "soil", "E": 1e7, "nu": 0.25, "rho": 2000, "friction_angle": 30}],
        "region": [{"name": "frame", "material": "concrete", "packing": "hexagonal", "rectangle": [0, 0, 0.5, 0.3], "radius": 0.05},
                   {"name": "ground", "material": "soil", "packing": "hexagonal", "rectangle": [2, 0, 2.5, 0.3], "radius": 0.05}],
        "links": {},
        "laws": {"elastic_wave": {"regions": ["frame", "ground"]}},
        "group": [{"name": "base", "box": [-1, -1, 3, 0.06]}],
        "bc": [{"group": "base", "kind": "fixed"}],
        "stage": [stage],
        "output": {"vtk": False},
    }  # fmt: skip
    case.update(overrides)
    return case


def _window_kinetic(sim, idx, steps, windows):
    """Kinetic energy of elements idx averaged over consecutive windows of `steps` steps."""
    m = sim.mass[idx]
    out = []
    for _ in range(windows):
        total = 0.0
        for _ in range(steps // 20):
            sim.step(20)
            total += 0.5 * np.sum(m * np.sum(sim.velocity[idx] ** 2, axis=1))
        out.append(total / (steps // 20))
    return np.array(out)


def test_mass_damping_acts_on_the_named_region_only():
    alpha = 3.0
    stage = {"name": "free", "duration": 1.0, "region_damping": [{"regions": ["ground"], "mass_damping": alpha}]}

    def swaying(block):
        sim = exdem.Simulation(_two_blocks(stage))
        sim.use_stage("free")
        idx = np.setdiff1d(sim.groups[block], sim.groups["base"])  # the base row is held
        v = np.zeros((sim.n, 2))
        v[idx, 0] = 0.01 * (sim.position[idx, 1] / 0.3)
        sim.velocity = v
        return sim, idx

    ground_sim, ground = swaying("ground")
    k_ground = _window_kinetic(ground_sim, ground, int(0.1 / ground_sim.dt), 4)
    # Mass damping takes energy at the rate α × 2 KE, so the mean kinetic energy decays as e^{-αt}.
    rate = -np.polyfit(0.1 * np.arange(4), np.log(k_ground), 1)[0]
    assert rate == pytest.approx(alpha, rel=0.1)
    # The frame block alone swaying: nothing damps it (the blocks are apart).
    frame_sim, _ = swaying("frame")
    start = frame_sim.energy()["kinetic"]
    frame_sim.step(5000)
    e = frame_sim.energy()
    assert abs(e["damping_dissipated"]) < 1e-12 * start and e["kinetic"] + e["elastic"] > 0.99 * start


def test_damping_relative_to_the_base_leaves_rigid_motion_alone():
    moving = [{"group": "base", "kind": "velocity", "dofs": ["x"], "value": 0.5}, {"group": "base", "kind": "fixed", "dofs": ["z", "rot"]}]
    stage = {"name": "ride", "steps": 2000, "mass_damping": 5.0}
    absolute = exdem.Simulation(_two_blocks(stage, bc=moving))
    relative = exdem.Simulation(_two_blocks({**stage, "damping_relative_to": "base"}, bc=moving))
    start = []
    for sim in (absolute, relative):
        sim.use_stage("ride")
        sim.velocity = np.tile([0.5, 0.0], (sim.n, 1))  # everything moving with the base from the start
        start.append(sim.energy()["balance"])
        sim.step(2000)
    # Absolute mass damping drags a block that only rides along with its base.
    assert absolute.energy()["damping_dissipated"] > 1e3 * max(abs(relative.energy()["damping_dissipated"]), 1e-12)
    # The books hold with the reference velocity's pull booked as damping work.
    assert abs(relative.energy()["balance"] - start[1]) < 1e-6 * relative.energy()["kinetic"]


def test_stiffness_damping_on_the_soil_only_keeps_the_structure_step():
    rayleigh = {"ratio": 0.05, "frequencies": [1.0, 10.0]}
    everywhere = {"name": "shaking", "steps": 10, "rayleigh": rayleigh}
    with pytest.raises(InputError, match=r"stage\[shaking\]\.rayleigh = .*lowers the critical step"):
        exdem.Simulation(_two_blocks(everywhere))
    soil_only = {"name": "shaking", "steps": 10, "region_damping": [{"regions": ["ground"], "rayleigh": rayleigh}]}
    sim = exdem.Simulation(_two_blocks(soil_only))
    assert sim.dt == pytest.approx(exdem.Simulation(_two_blocks({"name": "shaking", "steps": 10})).dt)


def test_region_damping_errors_name_the_field():
    bad = [
        ({"regions": ["ground"]}, r"region_damping\[0\]\.rayleigh = \(missing\)"),
        ({"regions": ["nowhere"], "mass_damping": 1.0}, r"region_damping\[0\]\.regions = nowhere"),
        ({"regions": ["ground"], "mass_damping": -1.0}, r"region_damping\[0\]\.mass_damping = -1"),
        ({"regions": [], "mass_damping": 1.0}, r"region_damping\[0\]\.regions = \[\]"),
    ]
    for entry, message in bad:
        with pytest.raises(InputError, match=message):
            exdem.Simulation(_two_blocks({"name": "s", "steps": 1, "region_damping": [entry]}))
    twice = [{"regions": ["ground"], "mass_damping": 1.0}, {"regions": ["ground"], "mass_damping": 2.0}]
    with pytest.raises(InputError, match=r"region_damping\[1\]\.regions = ground: element \d+ is already damped"):
        exdem.Simulation(_two_blocks({"name": "s", "steps": 1, "region_damping": twice}))
