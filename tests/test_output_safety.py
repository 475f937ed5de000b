"""Output safety (issue 13): a run writes inside ``--out`` only, never through a link placed there;
SIGTERM stops it like Ctrl-C; a write that fails mid-run still leaves summary.json saying so."""

import json
import os
import resource
import signal
import subprocess
import time

import pytest

import exdem
from conftest import EXDEM, long_case, small_case
from test_robustness import emit


def test_links_in_the_output_folder_are_replaced_never_written_through(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "victim.txt"
    victim.write_text("keep")
    out = tmp_path / "out"
    out.mkdir()
    names = ["energy.csv", "sensor_top.csv", "summary.json", "elements_final.csv", "links_final.csv", "elements.pvd"]
    for name in names:
        (out / name).symlink_to(victim)
    (out / "dangling.csv").symlink_to(outside / "made.csv")
    (out / "vtk").symlink_to(outside, target_is_directory=True)
    exdem.run(small_case(), out, progress=False)
    assert victim.read_text() == "keep" and sorted(p.name for p in outside.iterdir()) == ["victim.txt"]
    for name in names:
        assert (out / name).is_file() and not (out / name).is_symlink(), name
    assert not (out / "vtk").is_symlink() and list((out / "vtk").glob("frame_*.vtp"))
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"


def test_a_link_named_like_a_motion_history_is_replaced(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    out = tmp_path / "out"
    out.mkdir()
    record = tmp_path / "rec.csv"
    record.write_text("".join(f"{0.01 * k!r},{0.1 * (k % 7)!r}\n" for k in range(100)))
    motion = {"file": str(record), "unit": "m/s2", "baseline": "none"}
    case = small_case(bc=[{"group": "top", "kind": "acceleration", "dofs": ["x"], "motion": motion}], stage=[{"name": "shake", "steps": 20}])
    histories = exdem.case.prepare_case(case)[2]
    assert histories, "the case has a ground motion"
    for name in histories:
        (out / name).symlink_to(victim)
        (out / f".{name}.tmp").symlink_to(tmp_path / "made.csv")
    exdem.run(case, out, progress=False)
    assert victim.read_text() == "keep" and not (tmp_path / "made.csv").exists()
    assert all((out / name).is_file() and not (out / name).is_symlink() for name in histories)


@pytest.mark.parametrize("table,change,expected", [
    ("region", {"name": "a/b"}, 'region[0].name = "a/b": must not contain / or \\'),
    ("group", {"name": ".."}, 'group[0].name = "..": must not contain `..`'),
    ("group", {"name": "g" * 101}, "group[0].name = \"" + "g" * 101),
])  # fmt: skip
def test_region_and_group_names_that_could_leave_the_output_folder_are_refused_by_check(table, change, expected):
    case = small_case()
    case[table] = [dict(case[table][0], **change)]
    if table == "region":
        case["group"][0]["region"] = change["name"]
    with pytest.raises(exdem.InputError) as e:
        exdem.check(case)
    assert str(e.value).startswith(expected) and "\n" not in str(e.value), str(e.value)


def _long_run(tmp_path):
    path = tmp_path / "case.toml"
    # A history row every few steps, so that output appears at once whatever the machine's speed.
    path.write_text(emit(long_case(output={"history_interval": 1e-3})))
    return path


def _started_run(case, out):
    """`exdem run case --out out`, returned once it is stepping: waits on the run's output (history
    rows), not on the clock."""
    proc = subprocess.Popen([str(EXDEM), "run", str(case), "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while proc.poll() is None and not ((out / "energy.csv").exists() and (out / "energy.csv").stat().st_size > 2000):
        time.sleep(0.05)
    return proc


def test_sigterm_stops_a_run_like_ctrl_c(tmp_path):
    out = tmp_path / "out"
    proc = _started_run(_long_run(tmp_path), out)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate()
    assert proc.returncode == 4, err
    assert "interrupted at step" in err and len(err.splitlines()) == 1, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] > 0


def _file_size_limit(limit):
    def apply():
        # Past the limit a write fails with EFBIG (instead of the signal ending the process),
        # as on a full disk: the run must end with a failed summary, not without one.
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_write_that_fails_mid_run_leaves_a_failed_summary(tmp_path):
    out = tmp_path / "out"
    case = small_case(stage=[{"name": "long", "steps": 2000}], output={"history_interval": 1e-9, "vtk": False})
    path = tmp_path / "case.toml"
    path.write_text(emit(case))
    # energy.csv (a row per step, ~300 bytes) passes 48 KiB within the run; summary.json stays below.
    r = subprocess.run([str(EXDEM), "run", str(path), "--out", str(out)], capture_output=True, text=True, preexec_fn=_file_size_limit(48 * 1024))
    assert r.returncode == 4, r.stderr
    assert "File too large" in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "File too large" in summary["message"], summary["message"]
    assert 0 < summary["steps"] < 2000
    # The final states were still written; a running summary keeps room for the final one.
    assert (out / "elements_final.csv").is_file()
    assert os.path.getsize(out / "summary.json") < 16 * 1024


def test_a_running_summary_reserves_room_for_the_final_one(tmp_path):
    out = tmp_path / "out"
    proc = _started_run(_long_run(tmp_path), out)
    text = (out / "summary.json").read_text()
    proc.send_signal(signal.SIGINT)
    proc.communicate()
    assert json.loads(text)["status"] == "running" and len(text) >= 16 * 1024


def test_ctrl_c_stops_a_run_of_stages_shorter_than_the_old_polling_interval(tmp_path):
    # Was: a run looked for an interrupt every 256 steps of a stage, so 200-step stages ran on to the end.
    stages = [{"name": f"s{k}", "steps": 200} for k in range(500)]
    path = tmp_path / "case.toml"
    path.write_text(emit(small_case(model={"gravity": [0.0, 0.0]}, stage=stages, output={"history_interval": 1e-3, "vtk": False})))
    out = tmp_path / "out"
    proc = _started_run(path, out)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    assert proc.returncode == 4, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["steps"] < 500 * 200


def test_a_history_that_cannot_be_created_leaves_a_failed_summary(tmp_path):
    out = tmp_path / "out"
    (out / "sensor_top.csv").mkdir(parents=True)  # a folder where the sensor's history goes
    with pytest.raises(OSError) as e:
        exdem.run(small_case(), out, progress=False)
    assert "sensor_top.csv" in str(e.value) and "is a directory" in str(e.value)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["message"] == str(e.value) and summary["steps"] == 0
