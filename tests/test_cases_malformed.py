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


# --- issue 13: no traceback on any input; every error on one line ------------------------------

FEMA = '\ndofs = ["x"]\nmotion = { fema_p695 = 1111, duration = 1.0'
BAD_INPUT = {
    "non_utf8_byte": (GOOD.encode().replace(b'"base"', b'"ba\xffse"', 1), "case (line 2, column 12) = b'\\xff': not UTF-8"),
    "binary_garbage": (bytes(range(256)) * 4, "case (line 2, column 118) = b'\\x80': not UTF-8"),
    "datetime_value": (edit("duration = 0.01", "duration = 1979-05-27T07:32:00Z"), "stage[0].duration = 1979-05-27T07:32:00+00:00: a TOML date or time"),
    "local_date_value": (edit("safety = 0.5", "safety = 1979-05-27"), "time.safety = 1979-05-27: a TOML date or time"),
    "arrays_500_deep": ("x = " + "[" * 500 + "]" * 500 + "\n" + GOOD, "case (line 1) = TOML syntax"),
    "bc_integer": (GOOD[: GOOD.index("[[bc]]")].replace('title = "base"', 'title = "base"\nbc = 5') + GOOD[GOOD.index("[time]"):], "bc (line 3)"),
    "bc_list_of_integer": (GOOD[: GOOD.index("[[bc]]")].replace('title = "base"', 'title = "base"\nbc = [1]') + GOOD[GOOD.index("[time]"):], "bc[0] (line 3)"),
    "motion_a_list": (edit('kind = "fixed"', 'kind = "acceleration"\nmotion = [1]'), "bc[0].motion = [1]: must be a table"),
    "motion_a_string": (edit('kind = "fixed"', 'kind = "acceleration"\nmotion = "kobe"'), 'bc[0].motion = "kobe": must be a table'),
    "motion_huge_integer_pga": (edit('kind = "fixed"', 'kind = "acceleration"' + FEMA + ", pga = 1" + "0" * 400 + " }"), "bc[0].motion.pga = 1000"),
    "motion_datetime_delay": (edit('kind = "fixed"', 'kind = "acceleration"' + FEMA + ", delay = 1979-05-27T07:32:00Z }"), "bc[0].motion.delay = 1979-05-27T07:32:00+00:00"),
    "motion_device_file": (edit('kind = "fixed"', 'kind = "acceleration"\nmotion = { file = "/dev/zero" }'), "is a device, pipe or socket"),
    "nan_in_a_case_with_motions": (edit("E = 1e7", "E = nan").replace('kind = "fixed"', 'kind = "acceleration"' + FEMA + " }"), "material[0].E = nan: must be a finite number"),
    "sensor_name_path": (GOOD + '\n[[sensor]]\nname = "../../x"\ngroup = "bottom"\n', 'sensor[0].name = "../../x": must not contain /'),
    "sensor_name_slash": (GOOD + '\n[[sensor]]\nname = "a/b"\ngroup = "bottom"\n', 'sensor[0].name = "a/b"'),
    "sensor_name_backslash": (GOOD + '\n[[sensor]]\nname = "a\\\\b"\ngroup = "bottom"\n', 'sensor[0].name = "a\\\\b"'),
    "sensor_name_nul": (GOOD + '\n[[sensor]]\nname = "a\\u0000b"\ngroup = "bottom"\n', 'sensor[0].name = "a\\u0000b"'),
    "sensor_name_newline": (GOOD + '\n[[sensor]]\nname = "a\\nb"\ngroup = "bottom"\n', 'sensor[0].name = "a\\nb"'),
    "group_name_newline": (edit('group = "bottom"\nkind', 'group = "bot\\ntom"\nkind'), "bc[0].group"),
    "material_name_control": (edit('name = "sand"', 'name = "sa\\u0085nd"'), "\\x85"),
    # issue 13 item 2: sizes estimated before building, ranges of coordinates, velocities, accelerations
    "member_rows_1e9": (GOOD + '\n[[member]]\nname = "beam"\nmaterial = "sand"\npoints = [[0, 1], [1, 1]]\ndepth = 0.2\nrows = 1000000000\n', "member[beam].rows = 1000000000: the model would have about 4.330e18 elements"),
    "lattice_of_millions": (edit("radius = 0.025", "radius = 0.0002"), "region[block].radius = 0.0002: the model would have about 3.608e6 elements"),
    "random_packing_of_millions": (edit('packing = "hexagonal"', 'packing = "random"\nrmin = 0.0001\nrmax = 0.0002\nporosity = 0.2'), "region[block].rmin = 0.0001: the model would have about 5.457e6 elements"),
    "elements_far_apart": (GOOD.replace("[[wall]]", '[[region]]\nname = "far"\nmaterial = "sand"\npacking = "explicit"\nx = [5e6]\nz = [0.25]\nr = [0.025]\n\n[[wall]]', 1), "region[far].x = [5.0000e6, 2.2500e-1] to [5.0000e6, 2.7500e-1] m: with the rest of the model"),
    "element_at_2_64": (GOOD.replace("[[wall]]", '[[region]]\nname = "far"\nmaterial = "sand"\npacking = "explicit"\nx = [18446744073709551616.0]\nz = [0.25]\nr = [0.025]\n\n[[wall]]', 1), "region[far].x[0] = 18446744073709552000: outside the documented range ±1e7 m"),
    "gravity_1e30": (edit('title = "base"', 'title = "base"\n[model]\ngravity = [0, 1e30]'), "model.gravity[1] = 1e30: outside the documented range ±1e6 m/s²"),
    "sine_amplitude_1e308": (edit('kind = "fixed"', 'kind = "acceleration"\nsine = { amplitude = 1e308, frequency = 1 }'), "bc[0].sine.amplitude = 1e308: outside the documented range ±1e6 m/s²"),
    "velocity_1e9": (edit('kind = "fixed"', 'kind = "velocity"\nvalue = 1e9'), "bc[0].value = 1000000000: outside the documented range ±1e5 m/s"),
    "long_value": (edit('packing = "hexagonal"', 'packing = "' + "h" * 20000 + '"'), "region[0].packing"),
}


@pytest.mark.parametrize("name", sorted(BAD_INPUT))
def test_bad_input_gives_one_line_naming_field_and_value(cli, tmp_path, name):
    content, expected = BAD_INPUT[name]
    path = tmp_path / f"{name}.toml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    r = cli("check", path, timeout=60)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert r.stderr.startswith("exdem: error: ") and r.stderr.endswith("\n") and len(r.stderr.splitlines()) == 1, repr(r.stderr)
    assert expected in r.stderr, f"{expected!r} not in {r.stderr!r}"
    assert not re.search(r"Traceback|panicked|RUST_BACKTRACE", r.stderr), r.stderr
    assert len(r.stderr) < 1100, len(r.stderr)  # a long value is cut in the middle


def test_a_case_path_that_is_not_a_regular_file_is_refused(cli, tmp_path):
    import os

    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for path, expected in ((fifo, "is a device, pipe or socket, not a case file"), (tmp_path, "is a directory"), ("/dev/zero", "is a device")):
        r = cli("check", path, timeout=60)
        assert r.returncode == 2 and expected in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr


def test_command_line_errors_are_one_line(cli):
    for args in (("check",), ("frob",), ("modes", "x.toml", "--count", "many")):
        r = cli(*args, timeout=60)
        assert r.returncode == 2 and r.stderr.startswith("exdem: error: ") and len(r.stderr.splitlines()) == 1, r.stderr
    r = cli("--help", timeout=60)
    assert "exit status: 0 done" in r.stdout and "5 an internal error" in r.stdout
