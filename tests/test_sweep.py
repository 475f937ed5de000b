"""exdem sweep and post-sweep (issue 15): a sweep on a 2-worker local cluster with a worker killed
mid-run, idempotent re-runs, loopback binding, one-line errors in sweep files, the EDPs, and the
lognormal fragility fit."""

import json
import os
import re
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from exdem import cli
from exdem.ida import fit_fragility
from exdem.sweep import demands, load_sweep, resolve_runs, run_sweep

ROOT = Path(__file__).resolve().parents[1]
PIER = (ROOT / "examples/sweep_small/case.toml").read_text()


def write_sweep(folder: Path, body: str, case_text: str = PIER) -> Path:
    """The sweep_small pier as the base case, shortened: a 1.5 s window of the record."""
    case_text = case_text.replace("duration = 4.0, pga", "duration = 1.5, pga")
    (folder / "case.toml").write_text(case_text)
    path = folder / "sweep.toml"
    path.write_text('case = "case.toml"\n' + body)
    return path


EIGHT_RUNS = """
[motion]
tail = 0.2
[axes]
record = [1111, { fema_p695 = 1158, component = "a", start = 6.0 }]
scale = [0.5, 1.0, 2.0, 3.0]
[edp]
surface = "top"
drift = ["top", "base"]
"""


def _folders(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "runs").iterdir())


def test_sweep_survives_a_killed_worker_and_reruns_only_what_is_missing(tmp_path, dask_cluster):
    _, client = dask_cluster
    assert client.scheduler.address.startswith("tcp://127.0.0.1:")
    path = write_sweep(tmp_path, EIGHT_RUNS)
    out = tmp_path / "out"
    result, killed = {}, {}
    sweep = threading.Thread(target=lambda: result.update(df=run_sweep(path, out, client=client, progress=False)))
    sweep.start()
    # Fault injection: once a run is under way (its temporary folder exists), SIGKILL one worker.
    before = client.run(os.getpid)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not killed:
        busy = list((out / "runs").glob(".tmp-*")) if (out / "runs").is_dir() else []
        working = [a for a, keys in client.processing().items() if keys] if busy else []
        if working:
            addr = working[0]
            os.kill(before[addr], signal.SIGKILL)
            killed.update(addr=addr, run=busy[0].name)
        time.sleep(0.02)
    sweep.join(timeout=300)
    assert killed, "no run started"
    df = result["df"]
    assert len(df) == 8 and df["key"].is_unique
    assert (df["status"].eq("done") | df["collapse_by"].eq("unstable")).all(), df[["status", "error"]]
    assert not (df["status"] == "not run").any() and not df["error"].str.contains("KilledWorker").any()
    assert _folders(out) == sorted(df["key"]), "every run once, no temporary folder left"
    for key in df["key"]:
        row = json.loads((out / "runs" / key / "run.json").read_text())
        assert row["key"] == key and (out / "runs" / key / "summary.json").is_file()
    assert set(client.run(os.getpid).values()).isdisjoint({before[killed["addr"]]}), "the killed worker was replaced"
    assert killed["run"].split("-")[1] in set(df["key"]) and not (out / "runs" / killed["run"]).exists()
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 9 and csv[0].startswith("index,key,record,scale,")

    # A second run of the finished sweep submits nothing and leaves every folder alone.
    stamps = {k: (out / "runs" / k / "run.json").stat().st_mtime_ns for k in df["key"]}
    again = run_sweep(path, out, client=client, progress=False)
    assert again.attrs["submitted"] == 0 and again.equals(df)
    # Deleting one run's folder redoes that run only.
    gone = df["key"][3]
    import shutil

    shutil.rmtree(out / "runs" / gone)
    third = run_sweep(path, out, client=client, progress=False)
    assert third.attrs["submitted"] == 1 and _folders(out) == sorted(df["key"])
    for k, stamp in stamps.items():
        assert ((out / "runs" / k / "run.json").stat().st_mtime_ns == stamp) == (k != gone)

    # summary.json of a run names its motion: record, component, window, scale, PGA.
    (motion,) = json.loads((out / "runs" / df["key"][0] / "summary.json").read_text())["motions"]
    assert (motion["rsn"], motion["component"], motion["window"]) == (1111, "a", pytest.approx([4.0, 5.5]))
    assert motion["scale"] == pytest.approx(df["scale_applied"][0]) and motion["pga_g"] == pytest.approx(0.15)

    # post-sweep over the table: IDA and fragility files.
    assert cli.main(["post-sweep", str(out)]) == 0
    for name in ("ida.png", "fragility.png", "ida_curves.csv", "ida_fractiles.csv", "fragility.csv"):
        assert (out / "post" / name).is_file()


def test_local_cluster_binds_to_loopback():
    import psutil
    from distributed import LocalCluster  # noqa: F401 - the import the sweep's cluster needs

    from exdem.sweep import _client

    with _client(None, None, 1, 1, "127.0.0.1") as client:
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert all(a.startswith("tcp://127.0.0.1:") for a in client.nthreads())
        pids = [os.getpid(), *client.run(os.getpid).values()]
        listening = [c.laddr.ip for pid in pids for c in psutil.Process(pid).net_connections("tcp") if c.status == psutil.CONN_LISTEN]
        assert listening and set(listening) == {"127.0.0.1"}, listening
        assert client.run(lambda: os.environ.get("RAYON_NUM_THREADS")) == {a: "1" for a in client.nthreads()}


@pytest.mark.parametrize("body,names", [
    ('[axes]\nscale = [0.5, 0]\n', "axes.scale[1] = 0: a scale factor must be a positive number"),
    ('[axes]\nsclae = [1.0]\n', "axes.sclae = [1.0]: unknown key; did you mean `scale`?"),
    ('[axes]\nscale = []\n', "axes.scale = []: an axis is a non-empty list"),
    ('[axes]\npga = ["0.3q"]\n', 'axes.pga[0] = "0.3q": must be a positive number'),
    ('[axes]\n"material[3].E" = [1e8]\n', "axes.material[3].E = [100000000.0]: material has 1 entries; index 3 is outside"),
    ('[axes]\n"material.steel.E" = [1e8]\n', "has no entry named 'steel'"),
    ('[axes]\nrecord = [99999]\n', "axes.record[0].fema_p695 = 99999: not a record of the FEMA P695 sets"),
    ('[axes]\nsa = ["0.5g"]\n', "intensity.period = (missing): the sa axis (Sa(T1)) needs the period T1"),
    ('[axes]\nseed = [1]\n', "axes.seed[0] = 1: the base case has no random packing"),
    ('[axes]\nscale = [1.0]\npga = ["0.1g"]\n', "give one intensity axis"),
    ('[axes]\nscale = [1.0, 1.0]\n', "resolve to the same case"),
    ('[axes]\nscale = [1.0]\n[edp]\ndrift = ["top", "roof"]\n', 'edp.drift = ["top", "roof"]: must be [top, bottom]'),
])  # fmt: skip
def test_a_malformed_sweep_file_is_one_line_naming_the_axis(tmp_path, capsys, body, names):
    path = write_sweep(tmp_path, body)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("exdem: error: ") and names in err, err
    assert "Traceback" not in err and not (tmp_path / "out" / "runs").exists()


def test_record_axis_intensities_and_field_paths(tmp_path):
    body = """
[motion]
tail = 0.5
[axes]
record = ["1111b"]
sa = ["0.2g", 2.0]
"material.pier.E" = [3e8]
[intensity]
period = 0.3
"""
    sweep = load_sweep(write_sweep(tmp_path, body))
    runs = resolve_runs(sweep)
    assert [r.values for r in runs] == [{"record": "RSN1111b", "sa": "0.2g", "material.pier.E": 3e8}, {"record": "RSN1111b", "sa": 2.0, "material.pier.E": 3e8}]
    from exdem.case import _process
    from exdem.spectra import response_spectrum

    for r, target in zip(runs, (0.2 * 9.80665, 2.0)):
        spec = r.case["bc"][1]["motion"]
        assert (spec["fema_p695"], spec["component"], "pga" not in spec) == (1111, "b", True)
        m, _, _ = _process(spec, "bc[1].motion", tmp_path)  # as the engine will apply it
        assert response_spectrum(m.acceleration, m.dt, [0.3], 0.05).psa[0] == pytest.approx(target, rel=1e-9)
        assert r.case["stage"][1]["duration"] == pytest.approx(0.3 + 1.5 + 0.5 - 0.3)  # ends 0.5 s after the record
    assert runs[0].key != runs[1].key and re.fullmatch(r"[0-9a-f]{12}", runs[0].key)
    assert resolve_runs(load_sweep(tmp_path / "sweep.toml"))[0].key == runs[0].key  # stable


def test_demands_from_a_run_folder(tmp_path):
    """Peak and residual drift, peak acceleration, broken fraction, collapse, on known histories."""
    t = np.arange(0, 3.0001, 0.01)
    start = 1.0
    drift = np.where(t < start, 0.02, 0.02 + 0.05 * np.sin(2 * np.pi * (t - start)) * (t < 2.5) + 0.01 * (t >= 2.5))
    h = 2.0
    rows = lambda ux, ax: "time,ux,uz,vx,vz,ax,az,rot\n" + "".join(f"{a},{b},0,0,0,{c},0,0\n" for a, b, c in zip(t, ux, ax))  # noqa: E731
    (tmp_path / "sensor_base.csv").write_text(rows(0.1 * t, 0 * t))
    (tmp_path / "sensor_top.csv").write_text(rows(0.1 * t + h * drift, np.where(t < start, 9.0, 3 * np.cos(np.pi * t))))
    summary = {"motions": [{"pga": 2.5, "scale": 0.7, "delay": start}], "links": 200, "broken_links": {"tension": 7, "shear": 3},
               "sensors": [{"name": "base", "z": 0.5, "drift_below": None}, {"name": "top", "z": 0.5 + h, "drift_below": "base"}]}  # fmt: skip
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    d = demands(tmp_path, {"surface": "top", "collapse_drift": 0.06})
    assert d["peak_drift"] == pytest.approx(0.05, rel=1e-3)  # zeroed at the record's start
    assert d["residual_drift"] == pytest.approx(0.01, rel=1e-9)
    assert d["peak_surface_accel_m_s2"] == pytest.approx(3.0, rel=1e-6)  # from the start on: not the 9 before it
    assert (d["pga_m_s2"], d["scale_applied"], d["broken_fraction"]) == (2.5, 0.7, 0.05)
    assert (d["collapse"], d["collapse_by"]) == (False, "")
    assert demands(tmp_path, {"collapse_drift": 0.04})["collapse_by"] == "drift"
    assert demands(tmp_path, {}, unstable=True)["collapse_by"] == "unstable"


def test_fragility_mle_recovers_known_parameters():
    rng = np.random.default_rng(15)
    theta, beta = 0.8, 0.4
    im = np.repeat(np.geomspace(0.2, 3.0, 20), 60)
    from scipy.stats import norm

    collapsed = rng.random(im.size) < norm.cdf(np.log(im / theta) / beta)
    fit = fit_fragility(im, collapsed)
    assert fit["identifiable"] and fit["theta"] == pytest.approx(theta, rel=0.05) and fit["beta"] == pytest.approx(beta, rel=0.15)
    # The maximum is the likelihood's: no point of a fine grid around it does better.
    grid_t, grid_b = np.meshgrid(np.linspace(0.7, 0.9, 81), np.linspace(0.3, 0.5, 81))
    z = np.log(im[None, None, :] / grid_t[..., None]) / grid_b[..., None]
    ll = np.where(collapsed, norm.logcdf(z), norm.logsf(z)).sum(axis=-1)
    best = np.unravel_index(np.argmax(ll), ll.shape)
    assert (fit["theta"], fit["beta"]) == pytest.approx((grid_t[best], grid_b[best]), abs=0.003)
    # Separated data: no maximum; theta between the last survival and the first collapse.
    step = fit_fragility([0.5, 1.0, 2.0, 4.0], [False, False, True, True])
    assert not step["identifiable"] and step["theta"] == pytest.approx(np.sqrt(2.0)) and np.isnan(step["beta"])


def test_post_sweep_without_results_is_one_line(tmp_path, capsys):
    assert cli.main(["post-sweep", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no results.parquet or results.csv" in err, err


def test_explicit_runs_with_a_record_file_keep_their_keys_when_the_tree_moves(tmp_path):
    t = np.arange(0, 3.0, 0.01)
    body = """
[motion]
tail = 0.5
[[run]]
record = { file = "rec/burst.csv", unit = "g", start = 0.5, duration = 2.0 }
scale = 0.5
[[run]]
record = 1111
scale = 1.0
"material[0].E" = 4e8
"""
    keys = []
    for name in ("a", "b"):
        folder = tmp_path / name
        (folder / "rec").mkdir(parents=True)
        (folder / "rec" / "burst.csv").write_text("time,acc\n" + "".join(f"{x:.2f},{0.1 * np.sin(8 * x):.6f}\n" for x in t))
        runs = resolve_runs(load_sweep(write_sweep(folder, body)))
        spec = runs[0].case["bc"][1]["motion"]
        assert spec["file"] == str(folder / "rec" / "burst.csv") and spec["unit"] == "g" and "fema_p695" not in spec
        assert runs[0].values == {"record": "burst.csv", "scale": 0.5} and runs[1].case["material"][0]["E"] == 4e8
        keys.append([r.key for r in runs])
    assert keys[0] == keys[1]  # the record file counts by its content, not its path
