"""`exdem check` set-up warnings: each case below is valid input that builds the wrong model."""

from conftest import small_case
from exdem.setup_checks import setup_warnings

SOIL = {"name": "soil", "material": "rock", "packing": "hexagonal", "rectangle": [0, 0, 1.0, 0.5], "radius": 0.05}


def _soil_case(**overrides):
    case = small_case(region=[SOIL], wall=[], group=[{"name": "base", "region": "soil", "box": [-1, -1, 2, 0.06]}], sensor=[],
                      bc=[{"group": "base", "kind": "fixed"}])  # fmt: skip
    case.update(overrides)
    return case


def test_a_structure_above_the_soil_is_reported_floating():
    # The soil's top discs end at 0.5 − (0.5 mod √3 r) below the outline's top.
    block = {"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0.3, 0.5, 0.7, 0.7], "radius": 0.05}
    warnings = setup_warnings(_soil_case(region=[SOIL, block]))
    floating = [w for w in warnings if w.startswith("block:")]
    assert len(floating) == 1 and "rest on nothing" in floating[0] and " m from its lowest element" in floating[0]
    short = [w for w in warnings if w.startswith("region soil:")]
    assert len(short) == 1 and "at the top" in short[0] and "short of its outline (z = 0.5 m)" in short[0]


def test_a_block_resting_on_the_soil_is_not_reported():
    top = 0.05 + 0.05 * 3**0.5 * 4  # the soil's fifth row
    block = {"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0.3, top + 0.05, 0.7, top + 0.25], "radius": 0.05}
    assert not [w for w in setup_warnings(_soil_case(region=[SOIL, block])) if "rest on nothing" in w]


def test_a_side_group_taking_every_other_row_is_reported():
    # A box edge between the two columns of offset rows takes only the unshifted rows.
    groups = [{"name": "base", "region": "soil", "box": [-1, -1, 2, 0.06]}, {"name": "left", "region": "soil", "box": [-1, -1, 0.07, 1]},
              {"name": "right", "region": "soil", "box": [0.88, -1, 2, 1]}]  # fmt: skip
    case = _soil_case(group=groups, free_field=[{"group": "left", "normal": "-x"}, {"group": "right", "normal": "+x"}])
    warnings = setup_warnings(case)
    partial = [w for w in warnings if w.startswith("free_field[0]:")]
    assert len(partial) == 1 and "has elements on 3 of the 5 element rows" in partial[0]
    assert not [w for w in warnings if w.startswith("free_field[1]:")]


def test_the_cli_lists_members_and_warns(tmp_path, cli):
    from test_outputs import _toml

    block = {"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0.3, 0.5, 0.7, 0.7], "radius": 0.05}
    path = tmp_path / "case.toml"
    path.write_text(_toml(_soil_case(region=[SOIL, block])))
    proc = cli("check", path)
    assert proc.returncode == 0, proc.stderr
    assert "warning: block: " in proc.stdout and "warning: region soil:" in proc.stdout


def test_a_block_on_an_elastic_wave_soil_without_the_rotation_tie_is_reported():
    top = 0.05 + 0.05 * 3**0.5 * 4
    block = {"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0.3, top + 0.05, 0.7, top + 0.25], "radius": 0.05}
    laws = {"elastic_wave": {"regions": ["soil"]}, "element_springs": {"linked_pairs": "skip"}}
    case = _soil_case(region=[SOIL, block], links={}, laws=laws)
    rolling = [w for w in setup_warnings(case) if "rotation_tie = 0" in w]
    assert len(rolling) == 1 and "set rotation_tie = 1" in rolling[0]
    tied = _soil_case(region=[SOIL, block], links={}, laws={**laws, "elastic_wave": {"regions": ["soil"], "rotation_tie": 1.0}})
    assert not [w for w in setup_warnings(tied) if "rotation_tie" in w]
