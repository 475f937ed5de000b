"""Ground-motion specs of case files (``motion = {...}``): units, one-line errors naming the field,
windows, and the motion metadata and histories a run writes (issue 12, item 7)."""

import json
import math
import os

import numpy as np
import pytest
from conftest import small_case

import exdem
from exdem import InputError, motion
from exdem.case import history_name, load_case, prepare_case, resolve_motions

G = motion.G
DT, N = 0.01, 201  # the tiny test record: 0–2 s


@pytest.fixture
def rec(tmp_path):
    """A 2 s CSV record in m/s² (peak 1.0) beside the case; returns the folder."""
    t = np.arange(N) * DT
    a = np.sin(2 * np.pi * 2.0 * t) * np.sin(np.pi * t / t[-1]) ** 2
    a /= np.abs(a).max()
    t, a = t.tolist(), a.tolist()
    (tmp_path / "rec.csv").write_text("time,acc\n" + "\n".join(f"{x!r},{y!r}" for x, y in zip(t, a)) + "\n")
    (tmp_path / "zero.csv").write_text("".join(f"{x!r},0.0\n" for x in t))
    return tmp_path


def bc_case(spec, kind="acceleration", **extra):
    return {"bc": [{"group": "block", "kind": kind, "dofs": ["x"], "motion": spec, **extra}]}


def edge_case(spec, **extra):
    return {"absorbing": [{"group": "base", "input_x_motion": spec, **extra}]}


def csv(**kw):
    return {"file": "rec.csv", "unit": "m/s2", "baseline": "none", **kw}


def one_line_error(case, base, field):
    with pytest.raises(InputError) as info:
        resolve_motions(case, base)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert msg.startswith(field), f"{field!r} does not start {msg!r}"
    return msg


# --- pga: SI numbers, or strings with a unit --------------------------------------------------


@pytest.mark.parametrize("text,expected", [
    ("0.3g", 0.3 * G), ("0.3 g", 0.3 * G), ("0.3G", 0.3 * G), (" .3g ", 0.3 * G), ("300 gal", 3.0), ("300Gal", 3.0),
    ("300 cm/s2", 3.0), ("2.9 m/s2", 2.9), ("2.9m/s²", 2.9), ("1e-1g", 0.1 * G), (2.9, 2.9), (3, 3.0),
])  # fmt: skip
def test_pga_grammar(text, expected):
    assert motion.parse_pga(text) == pytest.approx(expected, rel=1e-15)


def test_pga_string_in_a_case_is_exactly_that_many_g(rec):
    out = resolve_motions(bc_case(csv(pga="0.3g")), rec)
    assert np.abs(out["bc"][0]["table"]["value"]).max() == pytest.approx(0.3 * 9.80665, rel=1e-13)
    out = resolve_motions(bc_case(csv(pga=2.9)), rec)  # a number is m/s²
    assert np.abs(out["bc"][0]["table"]["value"]).max() == pytest.approx(2.9, rel=1e-13)


def test_scaled_to_pga_is_si_by_default():
    m = motion.Motion(DT, np.sin(np.arange(N) * 0.3))
    assert m.scaled_to_pga(0.3).pga == pytest.approx(0.3, rel=1e-14)
    assert m.scaled_to_pga(0.3, unit="g").pga == pytest.approx(0.3 * G, rel=1e-14)
    assert m.scaled_to_pga("0.3 g").pga == pytest.approx(0.3 * G, rel=1e-14)
    with pytest.raises(InputError, match="own unit"):
        m.scaled_to_pga("0.3g", unit="gal")
    with pytest.raises(InputError, match="all zeros"):
        motion.Motion(DT, np.zeros(N)).scaled_to_pga(1.0)
    pair = motion.MotionPair(m, m.scaled(0.5)).scaled_to_pga(2.0)
    assert (pair.horizontal.pga, pair.vertical.pga) == pytest.approx((2.0, 1.0), rel=1e-14)


BAD_PGA = ["0.3q", "fast", "-1g", "0g", "0", "0.3", "1e400g", "nan g", "", math.nan, math.inf, -2.0, 0, True, [1], {"g": 0.3}]


@pytest.mark.parametrize("value", BAD_PGA, ids=repr)
def test_bad_pga_is_one_line_naming_field_value_and_rule(rec, value):
    msg = one_line_error(edge_case(csv(pga=value)), rec, "absorbing[0].input_x_motion.pga = ")
    assert 'must be a positive number (m/s²) or a string like "0.3g", "300 gal", "2.9 m/s2"' in msg
    if isinstance(value, str):
        assert json.dumps(value, ensure_ascii=False) in msg


# --- every other key ----------------------------------------------------------------------------


def _fifo(base):
    os.mkfifo(base / "pipe.csv")
    return "pipe.csv"


BAD = {
    # name: (spec, field, text in the message)
    "not_a_table": ("kobe", "bc[0].motion = ", "must be a table"),
    "no_source": ({"pga": 1.0}, "bc[0].motion = ", "exactly one source"),
    "two_sources": ({"fema_p695": 1111, "file": "rec.csv", "unit": "g"}, "bc[0].motion = ", "exactly one source"),
    "misspelt_key": (csv(pgaa=3.0), "bc[0].motion.pgaa = 3.0", "did you mean `pga`?"),
    "unknown_key": (csv(colour="red"), "bc[0].motion.colour", "accepted keys: fema_p695"),
    "rsn_unknown": ({"fema_p695": 99999}, "bc[0].motion.fema_p695 = 99999", "known RSNs: 68, 125"),
    "rsn_unknown_string": ({"fema_p695": "RSN99999"}, "bc[0].motion.fema_p695", "not a record"),
    "rsn_text": ({"fema_p695": "Kobe"}, "bc[0].motion.fema_p695", "record number"),
    "rsn_float": ({"fema_p695": 1111.5}, "bc[0].motion.fema_p695", "record number"),
    "rsn_bool": ({"fema_p695": True}, "bc[0].motion.fema_p695 = true", "record number"),
    "rsn_list": ({"fema_p695": [1111]}, "bc[0].motion.fema_p695", "record number"),
    "component_c": ({"fema_p695": 1111, "component": "c"}, "bc[0].motion.component", '"a" or "b"'),
    "component_number": ({"fema_p695": 1111, "component": 1}, "bc[0].motion.component", '"a" or "b"'),
    "component_with_file": (csv(component="a"), "bc[0].motion.component", "fema_p695 records only"),
    "file_table": ({"file": {"path": "rec.csv"}}, "bc[0].motion.file", "must be the path"),
    "file_empty": ({"file": ""}, "bc[0].motion.file", "must be the path"),
    "file_missing": ({"file": "nope.AT2"}, "bc[0].motion.file", "no such file"),
    "file_directory": ({"file": "."}, "bc[0].motion.file", "directory"),
    "file_dev_zero": ({"file": "/dev/zero"}, "bc[0].motion.file", "not a regular record file"),
    "file_fifo": (None, "bc[0].motion.file", "not a regular record file"),
    "file_malformed": ({"file": "bad.csv", "unit": "g"}, "bc[0].motion.file", "bad.csv:2: 'x' is not a number"),
    "unit_bad": (csv(unit="ft/s2"), "bc[0].motion.unit", "must be one of g, gal, cm/s2, m/s2"),
    "unit_number": (csv(unit=9.81), "bc[0].motion.unit", "must be one of"),
    "unit_missing": ({"file": "rec.csv"}, "bc[0].motion.unit = (missing)", "needs the unit"),
    "unit_with_fema": ({"fema_p695": 1111, "unit": "g"}, "bc[0].motion.unit", ".csv record files only"),
    "unit_with_at2": ({"file": "rec.AT2", "unit": "g"}, "bc[0].motion.unit", "only a .csv record"),
    "baseline_bad": (csv(baseline="spline"), "bc[0].motion.baseline", "polynomial, linear, mean, none"),
    "baseline_number": (csv(baseline=3), "bc[0].motion.baseline", "must be one of"),
    "bandpass_one": (csv(bandpass=[1.0]), "bc[0].motion.bandpass", "[f_low, f_high]"),
    "bandpass_text": (csv(bandpass="1-5"), "bc[0].motion.bandpass", "[f_low, f_high]"),
    "bandpass_string_corner": (csv(bandpass=[1, "x"]), "bc[0].motion.bandpass", "[f_low, f_high]"),
    "bandpass_negative": (csv(bandpass=[-1, 5]), "bc[0].motion.bandpass", "[f_low, f_high]"),
    "bandpass_nan": (csv(bandpass=[math.nan, 5]), "bc[0].motion.bandpass", "[f_low, f_high]"),
    "bandpass_inverted": (csv(bandpass=[5, 1]), "bc[0].motion.bandpass", "below the high corner"),
    "bandpass_nothing": (csv(bandpass=[0, 0]), "bc[0].motion.bandpass", "filters nothing"),
    "bandpass_nyquist": (csv(bandpass=[0.1, 80]), "bc[0].motion.bandpass", "Nyquist frequency 50 Hz"),
    "scale_zero": (csv(scale=0), "bc[0].motion.scale = 0", "non-zero"),
    "scale_nan": (csv(scale=math.nan), "bc[0].motion.scale = nan", "finite"),
    "scale_text": (csv(scale="2"), 'bc[0].motion.scale = "2"', "number"),
    "scale_bool": (csv(scale=True), "bc[0].motion.scale = true", "number"),
    "pga_and_scale": (csv(pga=1.0, scale=2.0), "bc[0].motion.scale", "either pga or scale"),
    "start_negative": (csv(start=-1.0), "bc[0].motion.start = -1.0", ">= 0"),
    "start_text": (csv(start="0"), "bc[0].motion.start", ">= 0"),
    "start_nan": (csv(start=math.nan), "bc[0].motion.start = nan", ">= 0"),
    "start_past_end": (csv(start=5.0), "bc[0].motion.start = 5.0", "starts at or beyond the record's end; the record runs 0–2 s (201 samples at dt = 0.01 s)"),
    "start_at_end": (csv(start=2.0), "bc[0].motion.start", "at or beyond the record's end"),
    "window_one_sample": (csv(start=1.995), "bc[0].motion.start", "fewer than 2 samples"),
    "duration_past_end": (csv(start=1.0, duration=10.0), "bc[0].motion.duration = 10.0", "past the record's end; the record runs 0–2 s"),
    "duration_two_steps_past": (csv(duration=2.02), "bc[0].motion.duration", "past the record's end"),
    "duration_zero": (csv(duration=0.0), "bc[0].motion.duration", "> 0"),
    "duration_inf": (csv(duration=math.inf), "bc[0].motion.duration = inf", "> 0"),
    "duration_short": (csv(duration=0.001), "bc[0].motion.duration", "fewer than 2 samples"),
    "delay_negative": (csv(delay=-0.5), "bc[0].motion.delay = -0.5", ">= 0"),
    "delay_text": (csv(delay="1s"), "bc[0].motion.delay", ">= 0"),
    "all_zero_record": ({"file": "zero.csv", "unit": "g", "pga": "0.3g"}, "bc[0].motion.pga", "all zeros"),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_motion_key_is_one_line_naming_the_field(rec, name):
    spec, field, text = BAD[name]
    if name == "file_fifo":
        spec = {"file": _fifo(rec), "unit": "g"}
    (rec / "bad.csv").write_text("0,1\n0.01,x\n")
    (rec / "rec.AT2").write_text("x\n")
    msg = one_line_error(bc_case(spec), rec, field)
    assert text in msg, msg


def test_oversized_record_file_is_refused(rec, monkeypatch):
    monkeypatch.setattr(motion, "MAX_RECORD_BYTES", 1000)
    msg = one_line_error(bc_case(csv()), rec, "bc[0].motion.file")
    assert "larger than" in msg


def test_motion_on_the_wrong_condition_or_twice(rec):
    one_line_error(bc_case(csv(), kind="fixed"), rec, 'bc[0].kind = "fixed"')
    one_line_error(bc_case(csv(), table={"time": [0, 1], "value": [0, 0]}), rec, "bc[0].table")
    one_line_error(edge_case(csv(), input_x={"time": [0, 1], "value": [0, 0]}), rec, "absorbing[0].input_x")
    one_line_error({**bc_case(csv()), "motions": []}, rec, "motions = []: written by exdem")


def test_bad_pga_from_a_case_file_via_the_command_is_one_line(rec, cli):
    from conftest import ROOT

    text = (ROOT / "tests" / "data" / "good.toml").read_text()
    path = rec / "case.toml"
    path.write_text(text.replace('kind = "fixed"', 'kind = "acceleration"\ndofs = ["x"]\nmotion = { fema_p695 = "RSN1111", pga = "0.3q" }', 1))
    r = cli("check", path, timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr, r.stderr
    assert 'bc[0].motion.pga = "0.3q": must be a positive number' in r.stderr


# --- accepted forms ------------------------------------------------------------------------------


def test_rsn_strings_and_window_end_within_one_step(rec):
    a = resolve_motions(bc_case({"fema_p695": 1111, "duration": 1.0}), rec)["bc"][0]["table"]
    for rsn in ("RSN1111", "1111", "rsn 1111"):
        assert resolve_motions(bc_case({"fema_p695": rsn, "duration": 1.0}), rec)["bc"][0]["table"] == a
    # an end up to one sample step past the record's last sample is the record's end
    t = resolve_motions(bc_case(csv(start=1.0, duration=1.009)), rec)["bc"][0]["table"]["time"]
    assert len(t) == 101 and t[-1] == pytest.approx(1.0)


# --- metadata and histories -----------------------------------------------------------------------


def test_metadata_of_a_fema_record_on_a_compliant_base(rec):
    raw = motion.fema_p695(1111, "a").baseline_corrected()
    spec = {"fema_p695": 1111, "component": "a", "start": 4.0, "duration": 7.0, "pga": "0.3g", "delay": 0.5}
    out = resolve_motions(edge_case(spec), rec)
    (info,) = out["motions"]
    assert set(info) == {"field", "source", "rsn", "component", "record", "applied_as", "scale", "pga", "pga_g",
                         "start", "duration", "window", "delay", "dt", "samples", "history"}  # fmt: skip
    assert info["field"] == "absorbing[0].input_x_motion"
    assert info["source"] == "FEMA P695 RSN 1111 component a" and (info["rsn"], info["component"]) == (1111, "a")
    assert "Kobe" in info["record"] and "Nishi-Akashi" in info["record"]
    assert info["applied_as"] == "outcrop velocity"
    assert info["pga"] == pytest.approx(0.3 * G, rel=1e-13) and info["pga_g"] == pytest.approx(0.3, rel=1e-13)
    window = raw.acceleration[400:1101]
    assert info["scale"] == pytest.approx(0.3 * G / np.abs(window).max(), rel=1e-12)
    assert (info["start"], info["duration"], info["delay"], info["dt"], info["samples"]) == pytest.approx((4.0, 7.0, 0.5, 0.01, 701))
    assert info["window"] == pytest.approx([4.0, 11.0])
    assert info["history"] == "motion_absorbing0_input_x.csv"
    json.dumps(out)  # plain data for the engine's summary.json
    incident = resolve_motions(edge_case(spec, input_kind="incident"), rec)["motions"][0]
    assert incident["applied_as"] == "incident velocity"


def test_metadata_of_a_file_record_and_histories(rec, monkeypatch):
    case = {"bc": [{"group": "block", "kind": "velocity", "dofs": ["x"], "motion": csv(scale=2.0, delay=0.25)},
                   {"group": "block", "kind": "acceleration", "dofs": ["z"], "motion": csv()}]}  # fmt: skip
    monkeypatch.chdir(rec)  # a dict case's files are relative to the working folder
    text, fmt, histories = prepare_case(case)
    assert fmt == "json"
    first, second = json.loads(text)["motions"]
    assert first["source"] == first["file"] == str(rec / "rec.csv") and "rsn" not in first
    assert first["record"] == "rec.csv" and first["window"] == pytest.approx([0.0, 2.0])
    assert (first["applied_as"], first["scale"], first["pga"]) == ("velocity", 2.0, pytest.approx(2.0))
    assert (second["applied_as"], second["scale"], second["history"]) == ("acceleration", 1.0, "motion_bc1.csv")
    assert sorted(histories) == ["motion_bc0.csv", "motion_bc1.csv"]
    time, accel = histories["motion_bc0.csv"]
    assert time[0] == 0.0 and accel[time < 0.25 - 1e-6].max() == 0.0  # at rest until the delay
    assert time[-1] == pytest.approx(2.25) and np.abs(accel).max() == pytest.approx(2.0)


def test_history_files_are_written_and_stale_ones_removed(tmp_path):
    from exdem.api import _write_motion_histories

    (tmp_path / "motion_bc7.csv").write_text("old\n")
    (tmp_path / "sensor_top.csv").write_text("kept\n")
    _write_motion_histories(tmp_path, {"motion_bc0.csv": (np.array([0.0, 0.5]), np.array([0.0, 1.5]))})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["motion_bc0.csv", "sensor_top.csv"]
    assert (tmp_path / "motion_bc0.csv").read_text() == "time,acceleration\n0.0,0.0\n0.5,1.5\n"


@pytest.mark.parametrize("field,name", [
    ("absorbing[0].input_x_motion", "motion_absorbing0_input_x.csv"), ("absorbing[12].input_z_motion", "motion_absorbing12_input_z.csv"),
    ("bc[2].motion", "motion_bc2.csv"),
])  # fmt: skip
def test_history_names(field, name):
    assert history_name(field) == name


def test_a_run_records_its_motions_in_summary_and_history(rec):
    """The full path: the engine copies ``motions`` into summary.json."""
    spec = csv(pga="0.1g", delay=0.01)
    case = small_case(wall=[], group=[], sensor=[], bc=[bc_case(spec)["bc"][0]], model={"gravity": [0, 0]},
                      stage=[{"name": "shake", "steps": 20}])  # fmt: skip
    case["bc"][0]["motion"]["file"] = str(rec / "rec.csv")
    out = rec / "run"
    out.mkdir()
    (out / "motion_old.csv").write_text("stale\n")
    summary = exdem.run(case, out, progress=False)
    on_disk = json.loads((out / "summary.json").read_text())
    assert summary["motions"] == on_disk["motions"] == json.loads(load_case(case)[0])["motions"]
    assert on_disk["motions"][0]["pga_g"] == pytest.approx(0.1)
    assert sorted(p.name for p in out.glob("motion_*.csv")) == ["motion_bc0.csv"]
    rows = (out / "motion_bc0.csv").read_text().splitlines()
    assert rows[0] == "time,acceleration" and len(rows) == 1 + 2 + N
