"""Elastic-wave law from Python: case keys, and its element fields (b, a, strain, stress) as numpy arrays."""

import numpy as np
import pytest

import exdem
from conftest import small_case


def wave_case(**laws):
    return small_case(
        wall=[],
        links={"gap_tolerance": 0.01},
        laws={"element_springs": {}, "elastic_wave": laws},
        model={"gravity": [0.0, 0.0]},
    )


def test_uniform_strain_gives_hookes_stress_in_the_element_fields():
    sim = exdem.Simulation(wave_case(corotational=False))
    x = sim.reference.copy()
    eps = 1e-4
    x[:, 0] *= 1 + eps
    sim.position = x
    # A vanishing step re-evaluates the forces without moving the elements.
    sim.dt = 1e-12
    sim.step(1)
    f = sim.element_fields()
    assert {"b", "a", "strain_xx", "strain_zz", "strain_xz", "stress_xx", "stress_zz", "stress_xz"} <= set(f)
    assert all(v.shape == (sim.n,) for v in f.values())
    # E = 1e7, ν = 0.25, plane strain: σ_xx = (λ+2μ) ε, σ_zz = λ ε, exact on any star.
    lam, mu = 1e7 * 0.25 / (1.25 * 0.5), 1e7 / 2.5
    inner = f["continuum"] > 0
    np.testing.assert_allclose(f["stress_xx"][inner], (lam + 2 * mu) * eps, rtol=1e-9)
    np.testing.assert_allclose(f["stress_zz"][inner], lam * eps, rtol=1e-9)
    np.testing.assert_allclose(f["b"][inner], eps, rtol=1e-9)


def test_bad_elastic_wave_key_names_the_field():
    with pytest.raises(exdem.InputError, match=r"laws\.elastic_wave\.gradient"):
        exdem.Simulation(wave_case(gradient="corected"))


def test_elastic_wave_can_be_limited_to_some_regions():
    rock = {"name": "rock", "E": 1e8, "nu": 0.25, "rho": 2000}
    case = {
        "material": [rock],
        "region": [{"name": "soil", "material": "rock", "packing": "hexagonal", "rectangle": [0, 0, 1, 0.5], "radius": 0.05},
                   {"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0, 0.5, 1, 1], "radius": 0.05}],
        "links": {"gap_tolerance": 0.2},
        "laws": {"elastic_wave": {"regions": ["soil"]}},
        "stage": [{"name": "s", "steps": 1}],
    }
    sim = exdem.Simulation(case)
    continuum = sim.element_fields()["continuum"]
    soil = sim.groups["soil"]
    assert continuum[soil].all() and not continuum[sim.groups["block"]].any()
    bad = dict(case, laws={"elastic_wave": {"regions": ["soyl"]}})
    with pytest.raises(exdem.InputError, match=r"laws.elastic_wave.regions.*did you mean `soil`"):
        exdem.Simulation(bad)


def test_link_state_shows_the_links_a_stretch_breaks():
    case = wave_case(corotational=False, breakage="brittle")
    case["material"] = [dict(case["material"][0], tensile_strength=1e4, cohesion=1e6)]
    sim = exdem.Simulation(case)
    assert sim.link_state.shape == (len(sim.links),) and not sim.link_state.any()
    # σ_xx ≈ E ε = 1e7 × 1e-2 = 1e5 Pa, ten times the tensile strength: the links along x break.
    x = sim.reference.copy()
    x[:, 0] *= 1.01
    sim.position = x
    sim.dt = 1e-12
    sim.step(1)
    state = sim.link_state
    assert set(np.unique(state)) <= {0, 1, 2} and (state == 2).sum() > len(state) // 4
