"""Checkpoint and restart (issue 15, item 5; docs/checkpoint.md): a run killed with SIGKILL and
resumed from its last checkpoint writes exactly the files of the run that was never stopped;
Simulation.save/load and pickling carry the whole state; bad checkpoints are refused on one line.

The model (tests/data/checkpoint_case.toml) has bars that yield, softening cracks and broken
links of the elastic-wave law, and frictional contacts with tangential history; a second one has
free-field sides and an absorbing base driven by an input velocity."""

import json
import pickle
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import exdem
from conftest import ROOT, small_case
from exdem.cli import main

CASE = ROOT / "tests" / "data" / "checkpoint_case.toml"


def case(steps=1500) -> dict:
    c = tomllib.loads(CASE.read_text())
    c["stage"][1]["steps"] = steps
    return c


def outputs(folder: Path) -> dict[str, bytes]:
    """Every file a run writes but summary.json (wall times) and the checkpoint itself."""
    files = {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    return {k: v for k, v in files.items() if k not in ("summary.json", "checkpoint.bin")}


def same_summary(a: dict, b: dict) -> None:
    for key in ("status", "steps", "time", "frames", "energy", "broken_links", "input_sha256", "warnings", "motions"):
        assert a[key] == b[key], key
    strip = lambda s: {k: v for k, v in s.items() if k != "wall_time_s"}  # noqa: E731
    assert [strip(s) for s in a["stages"]] == [strip(s) for s in b["stages"]]


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint8)


def test_a_run_killed_after_a_checkpoint_resumes_to_the_uninterrupted_result(tmp_path, capsys):
    steps = 3000  # long enough that the kill lands mid-run
    full, killed = tmp_path / "full", tmp_path / "killed"
    case_file = tmp_path / "case.toml"
    case_file.write_text(CASE.read_text().replace("steps = 1500", f"steps = {steps}"))
    checkpoint_steps = 700
    want_summary = exdem.run(case_file, full, progress=False)
    every = checkpoint_steps * exdem.Simulation(case_file).dt
    # The same run in a process killed (SIGKILL: no clean-up of any kind) once a checkpoint
    # exists; it inherits this process's RAYON_NUM_THREADS, so the thread counts are the same.
    proc = subprocess.Popen([sys.executable, "-m", "exdem.cli", "run", str(case_file), "--out", str(killed), "--checkpoint-every", repr(every)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    checkpoint = killed / "checkpoint.bin"
    # However slow the machine: until the checkpoint is there (or the run has ended, which the
    # assertion below reports).
    while not checkpoint.exists() and proc.poll() is None:
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run ended before it could be killed: lengthen it"
    assert '"status": "running"' in (killed / "summary.json").read_text()
    assert not (killed / "elements_final.csv").exists()
    assert main(["run", "--resume", str(killed)]) == 0
    said = capsys.readouterr().out
    assert f"resumed {killed} from its checkpoint at step" in said, said
    step = int(said.split("at step ")[1].split()[0])
    assert step % checkpoint_steps == 0 and 0 < step < steps + 300
    got, want = outputs(killed), outputs(full)
    assert sorted(got) == sorted(want)
    for name in want:
        assert got[name] == want[name], f"{name} differs from the uninterrupted run's"
    same_summary(json.loads((killed / "summary.json").read_text()), want_summary)


def test_resume_redoes_the_tail_of_a_finished_run_exactly(tmp_path):
    """The last checkpoint of a finished run is mid-run: resuming cuts every history back to it
    and writes the same rows, frames and final states again (through the Python API)."""
    first = exdem.run(case(), tmp_path, progress=False, checkpoint_every=1100 * exdem.Simulation(case()).dt)
    before = outputs(tmp_path)
    # The model reached every kind of state the checkpoint must carry.
    links = np.loadtxt(tmp_path / "links_final.csv", delimiter=",", skiprows=1)
    assert (links[:, 2] == 2).any() and first["broken_links"]["tension"] > 0
    # Temporary files a writer killed mid-write leaves (write_atomic's names) go; a user's stays.
    (tmp_path / "vtk" / ".frame_00002.vtp.4242.7.tmp").write_bytes(b"half a frame")
    (tmp_path / ".energy.csv.4242.8.tmp").write_bytes(b"half a history")
    (tmp_path / ".notes.tmp").write_text("mine")
    again = exdem.run(None, tmp_path, progress=False, resume=True)
    assert again["resumed_from"]["step"] == 1100
    assert (tmp_path / ".notes.tmp").read_text() == "mine"
    (tmp_path / ".notes.tmp").unlink()
    assert outputs(tmp_path) == before
    same_summary(again, first)
    # With the case, resume checks that it is the checkpoint's.
    other = case()
    other["material"][1]["friction_angle"] = 20
    with pytest.raises(exdem.InputError, match="checkpoint is of another case"):
        exdem.run(other, tmp_path, progress=False, resume=True)
    assert exdem.run(case(), tmp_path, progress=False, resume=True)["resumed_from"]["step"] == 1100


def free_field_section(steps):
    groups = [
        {"name": "base", "region": "block", "box": [-1, -1, 2, 0.03]},
        {"name": "top", "region": "block", "box": [-1, 0.2, 2, 1]},
        {"name": "left", "region": "block", "box": [-1, -1, 0.03, 1]},
        {"name": "right", "region": "block", "box": [0.47, -1, 2, 1]},
    ]
    pulse = {"time": [0.0, 0.004, 0.008], "value": [0.0, 0.05, 0.0]}
    return small_case(
        group=groups, wall=[], laws={"elastic_wave": {}, "element_springs": {}}, links={"gap_tolerance": 0.01},
        bc=[{"group": "base", "kind": "fixed", "dofs": ["z"]}],
        absorbing=[{"group": "base", "normal": "-z", "input_x": pulse}],
        free_field=[{"group": "left", "normal": "-x"}, {"group": "right", "normal": "+x"}],
        stage=[{"name": "gravity", "steps": 200, "local_damping": 0.5, "gravity_ramp": 0.002},
               {"name": "shake", "steps": steps, "mass_damping": 1.0}],
        output={"history_interval": 2e-4},
    )  # fmt: skip


def test_free_field_columns_and_absorbing_base_resume_exactly(tmp_path):
    section = free_field_section(800)
    dt = exdem.Simulation(section).dt
    first = exdem.run(section, tmp_path, progress=False, checkpoint_every=650 * dt)
    before = outputs(tmp_path)
    assert first["energy"]["radiated"] > 0
    again = exdem.run(section, tmp_path, progress=False, resume=True)
    assert again["resumed_from"]["step"] == 650
    assert outputs(tmp_path) == before


def stepped_simulation():
    sim = exdem.Simulation(case())
    sim.run_stage("settle")
    sim.use_stage("pull")
    sim.step(900)
    return sim


def state_of(sim):
    return [bits(a) for a in (sim.position, sim.velocity, sim.rotation, sim.angular_velocity, sim.force, sim.moment, sim.link_state)] + [
        bits(v) for v in sim.bars.values()
    ] + [bits(v) for v in sim.element_fields().values()]  # fmt: skip


def test_simulation_save_load_and_pickle_carry_the_whole_state(tmp_path):
    sim = stepped_simulation()
    # Yielded bars, cracks (damaged, broken links) and contacts are all in the state.
    assert (sim.bars["state"] == 1).any() and (sim.link_state == 2).any() and len(sim.contacts()[0]) >= 2
    size = sim.save(tmp_path / "state.bin")
    assert size == (tmp_path / "state.bin").stat().st_size > 10_000
    loaded = exdem.Simulation.load(tmp_path / "state.bin")
    unpickled = pickle.loads(pickle.dumps(sim))
    assert loaded.step_count == unpickled.step_count == sim.step_count == 1200
    copies = [loaded, unpickled]
    for other in copies:
        assert all(np.array_equal(a, b) for a, b in zip(state_of(other), state_of(sim)))
    for s in [sim, *copies]:
        s.step(300)
    for other in copies:
        assert other.time == sim.time and other.energy() == sim.energy()
        assert all(np.array_equal(a, b) for a, b in zip(state_of(other), state_of(sim)))
    # A run's checkpoint loads as a Simulation too: the model as it was there.
    run_dir = tmp_path / "run"
    exdem.run(case(300), run_dir, progress=False, checkpoint_every=500 * sim.dt)
    assert exdem.Simulation.load(run_dir / "checkpoint.bin").step_count == 500


def test_bad_checkpoints_are_refused_with_one_line(tmp_path, capsys):
    sim = exdem.Simulation(small_case())
    sim.step(5)
    path = tmp_path / "state.bin"
    sim.save(path)
    data = path.read_bytes()
    (tmp_path / "cut.bin").write_bytes(data[: len(data) // 2])
    with pytest.raises(exdem.InputError, match=r"checkpoint = .*cut\.bin: truncated or corrupt \(the header gives \d+ bytes of state, the file holds \d+\)"):
        exdem.Simulation.load(tmp_path / "cut.bin")
    flipped = bytearray(data)
    flipped[-3] ^= 0xFF
    (tmp_path / "flip.bin").write_bytes(bytes(flipped))
    with pytest.raises(exdem.InputError, match=r"truncated or corrupt \(its SHA-256 checksum does not match\)"):
        exdem.Simulation.load(tmp_path / "flip.bin")
    version = exdem.__version__.encode()
    other = data.replace(b"\x00" + version, b"\x00" + b"9" * len(version), 1)
    (tmp_path / "other.bin").write_bytes(other)
    with pytest.raises(exdem.InputError, match=rf"written by exdem 9+ \(format 1\), this is exdem {exdem.__version__}"):
        exdem.Simulation.load(tmp_path / "other.bin")
    with pytest.raises(exdem.InputError, match="truncated or corrupt"):
        exdem.api._from_state(data[:-1])  # what unpickling a damaged pickle comes to
    # The command (in this process): a truncated run checkpoint, a folder without one, both ways.
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "checkpoint.bin").write_bytes(data[:100])
    empty = tmp_path / "empty"
    empty.mkdir()

    def command(*args):
        status = main(["run", *map(str, args)])
        return status, capsys.readouterr().err

    status, err = command("--resume", run_dir)
    assert status == 2 and err.count("\n") == 1 and "truncated or corrupt" in err, err
    status, err = command("--resume", empty)
    assert status == 2 and err.count("\n") == 1, err
    assert err.startswith(f"exdem: error: --resume = {empty}: no checkpoint there (checkpoint.bin)")
    status, err = command(CASE, "--out", empty, "--resume", empty)
    assert status == 2 and "not both" in err
    status, err = command("--out", empty)
    assert status == 2 and "give a case and --out DIR" in err
