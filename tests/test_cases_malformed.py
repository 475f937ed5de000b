"""Malformed case files: each gives a one-line error naming the field, never a panic or traceback."""

import re

import pytest

from conftest import ROOT

GOOD = (ROOT / "tests" / "data" / "good.toml").read_text()


def edit(old, new):
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


def drop(line):
    return edit(line + "\n", "")


MALFORMED = {
    "missing_material_E": (drop("E = 1e7"), "material[0].E"),
    "negative_E": (edit("E = 1e7", "E = -1e7"), "material[sand].E"),
    "nu_half": (edit("nu = 0.25", "nu = 0.5"), "material[sand].nu"),
    "nu_above_half": (edit("nu = 0.25", "nu = 0.7"), "material[sand].nu"),
    "zero_density": (edit("rho = 2000", "rho = 0"), "material[sand].rho"),
    "damping_ratio_one": (edit("damping_ratio = 0.1", "damping_ratio = 1.0"), "material[sand].damping_ratio"),
    "friction_angle_90": (edit("friction_angle = 30", "friction_angle = 90"), "material[sand].friction_angle"),
    "misspelt_material_key": (edit("friction_angle = 30", "frictoin_angle = 30"), "friction_angle"),
    "unknown_top_level_key": ("foo = 1\n" + GOOD, "foo"),
    "unknown_key_in_stage": (GOOD + "\nfoo = 1\n", "stage[0].foo"),
    "unknown_region_key": (edit('packing = "hexagonal"', 'packing = "hexagonal"\nradios = 0.05'), "radios"),
    "bad_packing_kind": (edit('packing = "hexagonal"', 'packing = "hexagon"'), "region[0].packing"),
    "negative_radius": (edit("radius = 0.025", "radius = -0.025"), "region[block].radius"),
    "missing_radius": (drop("radius = 0.025"), "region[block].radius"),
    "inverted_rectangle": (edit("rectangle = [0, 0, 1, 0.5]", "rectangle = [1, 0, 0, 0.5]"), "region[block].rectangle"),
    "unknown_region_material": (edit('material = "sand"\npacking', 'material = "snad"\npacking'), "region[block].material"),
    "duplicate_material": (GOOD.replace("[[region]]", '[[material]]\nname = "sand"\nE = 1\nnu = 0.1\nrho = 1\n\n[[region]]', 1), "material[sand].name"),
    "empty_group": (edit("box = [-1, -1, 2, 0.03]", "box = [5, 5, 6, 6]"), "group[bottom]"),
    "group_unknown_region": (edit('region = "block"\nbox', 'region = "blok"\nbox'), "group[bottom].region"),
    "bc_unknown_group": (edit('group = "bottom"\nkind', 'group = "bottm"\nkind'), "bc[0].group"),
    "bc_bad_kind": (edit('kind = "fixed"', 'kind = "pinned"'), "bc[0].kind"),
    "bc_bad_dof": (edit('kind = "fixed"', 'kind = "fixed"\ndofs = ["y"]'), "bc[0].dofs"),
    "bc_velocity_without_value": (edit('kind = "fixed"', 'kind = "velocity"'), "bc[0].value"),
    "dt_above_critical": (edit("safety = 0.5", "dt = 1.0"), "time.dt"),
    "safety_above_one": (edit("safety = 0.5", "safety = 2.0"), "time.safety"),
    "stage_without_length": (drop("duration = 0.01"), "stage[settle].duration"),
    "stage_negative_duration": (edit("duration = 0.01", "duration = -1.0"), "stage[settle].duration"),
    "stage_local_damping_one": (edit("local_damping = 0.5", "local_damping = 1.0"), "stage[settle].local_damping"),
    "stage_unknown_wall": (edit("local_damping = 0.5", 'local_damping = 0.5\nwalls = ["flor"]'), "stage[settle].walls"),
    "no_stage": (GOOD[: GOOD.index("[[stage]]")], "stage"),
    "overlapping_walls": (GOOD.replace("[[group]]", '[[wall]]\nname = "floor2"\nfrom = [1.0, 0]\nto = [3.0, 0]\nmaterial = "sand"\n\n[[group]]', 1), "wall[floor2]"),
    "zero_length_wall": (edit("to = [2, 0]", "to = [-1, 0]"), "wall[floor]"),
    "wall_unknown_material": (edit('to = [2, 0]\nmaterial = "sand"', 'to = [2, 0]\nmaterial = "steel"'), "wall[floor].material"),
    "sensor_without_target": (GOOD + '\n[[sensor]]\nname = "s"\n', "sensor[s].group"),
    "negative_gap_tolerance": (GOOD + "\n[links]\ngap_tolerance = -0.1\n", "links.gap_tolerance"),
    "string_for_number": (edit("E = 1e7", 'E = "stiff"'), "material[0].E"),
    "toml_syntax": (edit("E = 1e7", "E = = 1e7"), "case"),
    "random_porosity_out_of_range": (edit('packing = "hexagonal"', 'packing = "random"\nrmin = 0.02\nrmax = 0.03\nporosity = 1.5'), "region[block].porosity"),
    "random_rmax_below_rmin": (edit('packing = "hexagonal"', 'packing = "random"\nrmin = 0.03\nrmax = 0.02\nporosity = 0.3'), "region[block].rmax"),
    "no_law_enabled": (GOOD + "\n[laws.element_springs]\nenabled = false\n", "laws"),
    "negative_kn": (GOOD + "\n[laws.element_springs]\nkn = -5\n", "laws.element_springs.kn"),
}


def test_the_base_case_is_valid(cli, tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    r = cli("check", path)
    assert r.returncode == 0, r.stderr
    assert "elements:" in r.stdout


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_case_gives_one_line_error_naming_the_field(cli, tmp_path, name):
    text, field = MALFORMED[name]
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    r = cli("check", path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip()
    assert err.count("\n") == 0, err
    assert err.startswith("exdem: error: "), err
    assert field in err, f"{field!r} not in {err!r}"
    assert not re.search(r"Traceback|panicked|RUST_BACKTRACE", r.stderr), err


def test_misspelt_key_suggests_the_right_one(cli, tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text(MALFORMED["misspelt_material_key"][0])
    r = cli("check", path)
    assert "did you mean `friction_angle`" in r.stderr


def test_missing_case_file_is_a_clear_error(cli, tmp_path):
    r = cli("check", tmp_path / "nope.toml")
    assert r.returncode == 2 and "not found" in r.stderr and "Traceback" not in r.stderr


def test_elements_starting_inside_a_wall_are_an_error(cli, tmp_path):
    path = tmp_path / "inside.toml"
    path.write_text(edit("from = [-1, 0]\nto = [2, 0]", "from = [-1, 0.02]\nto = [2, 0.02]"))
    r = cli("check", path)
    assert r.returncode == 2 and "wall[floor]" in r.stderr and "overlaps it by" in r.stderr, r.stderr
