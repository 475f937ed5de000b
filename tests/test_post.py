"""exdem post: spectra and transfer function of a run's sensor histories."""

import numpy as np
import pytest

from exdem import InputError, post, spectra

HEADER = "time,ux,uz,vx,vz,ax,az,rot"


def write_sensor(folder, name, t, ax, az):
    rows = [HEADER] + [f"{ti!r},0,0,0,0,{a!r},{b!r},0" for ti, a, b in zip(t.tolist(), ax.tolist(), az.tolist())]
    (folder / f"sensor_{name}.csv").write_text("\n".join(rows) + "\n")


def fir_run(folder, dt=0.002, n=2048):
    """base: noise, then quiet; surface: base[n] + 0.5 base[n−1] (a known, smooth |H|)."""
    rng = np.random.default_rng(11)
    base = np.zeros(n)
    base[: n - 300] = rng.normal(size=n - 300)
    surface = base + 0.5 * np.concatenate([[0.0], base[:-1]])
    t = np.arange(n) * dt
    write_sensor(folder, "base", t, base, 0.5 * base)
    write_sensor(folder, "surface", t, surface, 0.5 * surface)
    return t, base, surface


def read_csv(path):
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_post_writes_spectra_fourier_and_transfer(tmp_path):
    t, base, surface = fir_run(tmp_path)
    written = post.post(tmp_path, fmax=50.0)
    names = {p.name for p in written}
    for s in ("base", "surface"):
        assert {f"spectra_{s}.csv", f"spectra_{s}.png", f"fourier_{s}.csv", f"fourier_smoothed_{s}.csv", f"fourier_{s}.png"} <= names
    assert {"transfer_surface_base.csv", "transfer_surface_base.png"} <= names
    assert all(p.stat().st_size > 0 for p in written)

    header, data = read_csv(tmp_path / "post" / "spectra_surface.csv")
    assert header[:5] == ["period_s", "sd_x_m", "psv_x_m_s", "psa_x_m_s2", "sa_x_m_s2"]
    ref = spectra.response_spectrum(0.5 * surface, 0.002, data[:, 0])
    assert np.allclose(data[:, 7], ref.psa, rtol=1e-8)

    header, data = read_csv(tmp_path / "post" / "fourier_base.csv")
    f, fas = spectra.fourier_amplitude(base, 0.002)
    assert header == ["frequency_hz", "fas_x_m_s", "fas_z_m_s"] and data[-1, 0] <= 50.0
    assert np.allclose(data[:, 1], fas[: data.shape[0]], rtol=1e-8)

    header, data = read_csv(tmp_path / "post" / "transfer_surface_base.csv")
    assert header == ["frequency_hz", "tf_x", "tf_z"]
    exact = np.abs(1 + 0.5 * np.exp(-2j * np.pi * data[:, 0] * 0.002))
    mid = (data[:, 0] > 1.0) & (data[:, 0] < 45.0)
    assert np.max(np.abs(data[mid, 1] / exact[mid] - 1)) < 1e-2
    assert np.max(np.abs(data[mid, 2] / exact[mid] - 1)) < 1e-2


def test_fine_step_is_resampled_and_start_drops_rows(tmp_path):
    dt = 1e-4
    t = np.arange(20000) * dt
    a = np.sin(2 * np.pi * 5.0 * t) * (t >= 0.5)
    write_sensor(tmp_path, "top", t, a, 0 * a)
    m = post.sensor_motions(tmp_path / "sensor_top.csv", start=0.5, fmax=50.0)
    assert m["x"].dt == pytest.approx(1 / 500) and m["x"].t0 == pytest.approx(0.5)
    assert np.max(np.abs(m["x"].acceleration[10:-10])) == pytest.approx(1.0, rel=1e-2)
    written = post.post(tmp_path, out=tmp_path / "elsewhere", start=0.5, figures=False)
    assert all(p.parent == tmp_path / "elsewhere" for p in written) and not any(p.suffix == ".png" for p in written)


def test_errors_name_file_and_line(tmp_path):
    with pytest.raises(FileNotFoundError):
        post.post(tmp_path / "missing")
    with pytest.raises(InputError, match="no sensor_"):
        post.post(tmp_path)
    t = np.arange(10) * 0.01
    t[6] += 0.004
    write_sensor(tmp_path, "a", t, np.ones(10), np.ones(10))
    with pytest.raises(InputError, match=r"sensor_a.csv:8: the history step is not constant"):
        post.post(tmp_path)
    (tmp_path / "sensor_a.csv").write_text(HEADER + "\n0,0,0,0,0,x,0,0\n")
    with pytest.raises(InputError, match=r"sensor_a.csv:2: a value is not a number"):
        post.post(tmp_path)
    (tmp_path / "sensor_a.csv").write_text("time,ax\n0,1\n")
    with pytest.raises(InputError, match=r"sensor_a.csv:1: sensor history header"):
        post.post(tmp_path)


def test_cli_post(tmp_path, cli):
    fir_run(tmp_path)
    r = cli("post", tmp_path, "--no-figures")
    assert r.returncode == 0, r.stderr
    assert "transfer_surface_base.csv" in r.stdout
    r = cli("post", tmp_path / "nope")
    assert r.returncode == 2 and "no such run folder" in r.stderr


def test_storey_drift_from_sensors_named_in_the_case(tmp_path):
    from conftest import small_case

    import exdem
    from exdem.post import post

    v = 0.01
    case = small_case(
        wall=[], model={"gravity": [0.0, 0.0]},
        group=[{"name": "roof", "region": "block", "box": [-1, 0.2, 2, 1]}, {"name": "footing", "region": "block", "box": [-1, -1, 2, 0.03]}],
        bc=[{"group": "roof", "kind": "velocity", "dofs": ["x"], "value": v}, {"group": "footing", "kind": "fixed"}],
        sensor=[{"name": "roof", "group": "roof", "drift_below": "footing"}, {"name": "footing", "group": "footing"}],
        stage=[{"name": "push", "steps": 200}],
    )
    summary = exdem.run(case, tmp_path, progress=False)
    written = post(tmp_path, tmp_path / "post")
    assert tmp_path / "post" / "drift_roof.csv" in written and tmp_path / "post" / "drift.png" in written
    d = np.genfromtxt(tmp_path / "post" / "drift_roof.csv", delimiter=",", names=True)
    z = {s["name"]: s["z"] for s in summary["sensors"]}
    assert d["drift_ratio"][-1] == pytest.approx(v * d["time_s"][-1] / (z["roof"] - z["footing"]), rel=1e-9)
    with pytest.raises(exdem.InputError, match=r"sensor\[footing\]\.drift_below"):
        bad = dict(case, sensor=[{"name": "roof", "group": "roof"}, {"name": "footing", "group": "footing", "drift_below": "roof"}])
        exdem.Simulation(bad)
