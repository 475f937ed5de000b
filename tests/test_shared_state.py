"""The shared gravity state (issue 15, item 2): a sweep computes one gravity state per distinct model
and starts every run of that model from it, with the results of runs done whole; re-runs reuse a
state and recompute an unreadable one; a run from another model's state is refused."""

import json
import shutil
from pathlib import Path

import pytest

import exdem
from exdem import cli
from exdem.sweep import gravity_key, load_sweep, resolve_runs, run_sweep

ROOT = Path(__file__).resolve().parents[1]
PIER = (ROOT / "examples/sweep_small/case.toml").read_text().replace("duration = 4.0, pga", "duration = 1.0, pga")

# Two records x two tensile strengths (two models): 4 runs, 2 gravity states.
SWEEP = """
[motion]
tail = 0.1
[axes]
"material.pier.tensile_strength" = [1.2e6, 2.4e6]
record = [1111, { fema_p695 = 1158, component = "a", start = 6.0 }]
[edp]
surface = "top"
drift = ["top", "base"]
"""


@pytest.fixture(scope="module")
def client(dask_cluster):
    return dask_cluster[1]


def _sweep(folder: Path, extra: str = "") -> Path:
    folder.mkdir(exist_ok=True)
    (folder / "case.toml").write_text(PIER)
    path = folder / "sweep.toml"
    path.write_text('case = "case.toml"\n' + extra + SWEEP)
    return path


def _histories(run: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(run.glob("*.csv"))}


def test_one_state_per_model_and_the_results_of_whole_runs(tmp_path, client):
    shared, whole = tmp_path / "shared", tmp_path / "whole"
    df = run_sweep(_sweep(tmp_path / "a"), shared, client=client, progress=False)
    ref = run_sweep(_sweep(tmp_path / "b", "shared_gravity = false\n"), whole, client=client, progress=False)
    assert list(df["status"]) == ["done"] * 4 and list(ref["status"]) == ["done"] * 4
    states = sorted(p.name for p in (shared / "states").iterdir())
    assert len(states) == 2 and all(s.endswith(".bin") for s in states), states
    assert not (whole / "states").exists()
    runs = resolve_runs(load_sweep(tmp_path / "a" / "sweep.toml"))
    for r in runs:
        summary = json.loads((shared / "runs" / r.key / "summary.json").read_text())
        assert Path(summary["initial_state"]["path"]).name == f"{gravity_key(r.case)}.bin"
        assert "initial_state" not in json.loads((whole / "runs" / r.key / "summary.json").read_text())
        # Every history (the gravity stage's rows included) is the whole run's, bit for bit.
        assert _histories(shared / "runs" / r.key) == _histories(whole / "runs" / r.key), r.key
    for col in ("peak_drift", "peak_surface_accel_m_s2", "residual_drift", "broken_fraction", "collapse"):
        assert list(df[col]) == list(ref[col]), col

    # A re-run does nothing; with one run's folder gone and its state damaged, the state is
    # computed again and the run redone from it.
    again = run_sweep(tmp_path / "a" / "sweep.toml", shared, client=client, progress=False)
    assert again.attrs["submitted"] == 0
    key, g = runs[0].key, gravity_key(runs[0].case)
    before = _histories(shared / "runs" / key)
    shutil.rmtree(shared / "runs" / key)
    (shared / "states" / f"{g}.bin").write_bytes(b"EXDEMCKP truncated")
    redo = run_sweep(tmp_path / "a" / "sweep.toml", shared, client=client, progress=False)
    assert redo.attrs["submitted"] == 1 and list(redo["status"]) == ["done"] * 4
    assert exdem._core.state_info(str(shared / "states" / f"{g}.bin"))[0] > 0
    assert _histories(shared / "runs" / key) == before


def test_a_run_from_another_models_state_is_refused_in_one_line(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(PIER.replace("duration = 5.0", "duration = 0.05"))
    assert cli.main(["run", str(case), "--out", str(tmp_path / "g"), "--save-state", str(tmp_path / "g.bin")]) == 0
    assert "saved to" in capsys.readouterr().out
    # Only a later stage differs: accepted; a material differs: refused, naming it.
    later = tmp_path / "later.toml"
    later.write_text(case.read_text().replace("mass_damping = 0.5", "mass_damping = 0.8"))
    summary = exdem.run(later, tmp_path / "later", progress=False, initial_state=tmp_path / "g.bin")
    assert summary["status"] == "completed" and summary["initial_state"]["step"] == summary["stages"][0]["steps"]
    other = tmp_path / "other.toml"
    other.write_text(case.read_text().replace("E = 3.0e8", "E = 3.5e8"))
    assert cli.main(["run", str(other), "--out", str(tmp_path / "o"), "--initial-state", str(tmp_path / "g.bin")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("exdem: error: initial_state = ") and "material[0].E = 300000000.0" in err and "\n" not in err, err
    # A motion that starts within the gravity stage acts there: refused too.
    early = tmp_path / "early.toml"
    early.write_text(case.read_text().replace("delay = 0.3", "delay = 0.1"))
    with pytest.raises(exdem.InputError, match=r"^initial_state = .*bc\[1\] \(group base\) prescribes"):
        exdem.run(early, tmp_path / "e", progress=False, initial_state=tmp_path / "g.bin")
