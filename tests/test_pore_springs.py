"""Pore springs through the case file and the run driver: keys, errors, crack map output."""

import csv

import pytest

import exdem
from exdem.plots import crack_map

BEAM = """
title = "pulled bar"
[model]
gravity = [0, 0]
[[material]]
name = "concrete"
E = 2e10
nu = 0.2
rho = 2400
friction_angle = 30
cohesion = 4e6
tensile_strength = 2e6
[[region]]
name = "bar"
material = "concrete"
packing = "hexagonal"
rectangle = [0, 0, 1.0, 0.2]
radius = 0.025
[laws.pore_springs]
[[group]]
name = "left"
box = [-1, -1, 0.03, 1]
[[group]]
name = "right"
box = [0.97, -1, 2, 1]
[[bc]]
group = "left"
kind = "fixed"
[[bc]]
group = "right"
kind = "velocity"
dofs = ["x"]
value = 0.5
[[stage]]
name = "pull"
duration = 2e-3
[output]
vtk = false
"""


def test_a_pulled_bar_breaks_in_tension_and_the_crack_map_draws(tmp_path):
    summary = exdem.run(BEAM, tmp_path, progress=False)
    assert summary["broken_links"]["tension"] > 0
    rows = list(csv.DictReader(open(tmp_path / "links_final.csv")))
    assert len(rows) == summary["links"]
    broken = [r for r in rows if r["state"] == "2"]
    assert len(broken) == summary["broken_links"]["tension"] + summary["broken_links"]["shear"]
    assert all(r["mode"] in ("1", "2") for r in broken)
    ax = crack_map(tmp_path)
    assert len(ax.collections) >= 2


@pytest.mark.parametrize(
    "change, field",
    [
        ('[laws.pore_springs]', "material[concrete].nu"),
        ("tensile_strength = 2e6", "material[concrete].tensile_strength"),
        ('[laws.pore_springs]\nbreakage = "softening"', "laws.pore_springs.fracture_energy"),
        ("[laws.pore_springs]\nc1 = 0.8", "laws.pore_springs.c2"),
    ],
)
def test_bad_pore_spring_input_names_the_field(change, field):
    text = BEAM
    if field == "material[concrete].nu":
        text = text.replace("nu = 0.2", "nu = 0.3")
    elif field.endswith("tensile_strength"):
        text = text.replace(change, "")
    else:
        text = text.replace("[laws.pore_springs]", change)
    with pytest.raises(Exception) as err:
        exdem.check(text)
    assert str(err.value).startswith(field), str(err.value)
