"""exdem post: spectra and transfer function of a run's sensor histories."""

import json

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


def note(path):
    """The comment line under a post CSV's column names (start, damping, smoothing, notes)."""
    line = path.read_text().splitlines()[1]
    assert line.startswith("# ")
    return line[2:]


def test_post_writes_spectra_fourier_and_transfer(tmp_path):
    t, base, surface = fir_run(tmp_path)
    written = post.post(tmp_path, fmax=50.0)
    names = {p.name for p in written}
    for s in ("base", "surface"):
        assert {f"spectra_{s}.csv", f"spectra_{s}.png", f"fourier_{s}.csv", f"fourier_{s}.png"} <= names
    assert {"transfer_surface_base.csv", "transfer_surface_base.png", "post.json"} <= names
    assert not any(n.startswith("fourier_smoothed") for n in names), "smoothing is off by default"
    assert all(p.stat().st_size > 0 for p in written)

    header, data = read_csv(tmp_path / "post" / "spectra_surface.csv")
    assert header[:5] == ["period_s", "sd_x_m", "psv_x_m_s", "psa_x_m_s2", "sa_x_m_s2"]
    ref = spectra.response_spectrum(0.5 * surface, 0.002, data[:, 0])
    assert np.allclose(data[:, 7], ref.psa, rtol=1e-8)

    header, data = read_csv(tmp_path / "post" / "fourier_base.csv")
    f, fas = spectra.fourier_amplitude(base, 0.002)
    assert header == ["frequency_hz", "fas_x_m_s", "fas_z_m_s"] and data[-1, 0] <= 50.0
    assert np.allclose(data[:, 1], fas[: data.shape[0]], rtol=1e-8)

    # Raw by default: at the FFT frequencies the ratio is the filter's |H| to rounding (the
    # Konno–Ohmachi-smoothed ratio was within 1e-2 only, and lower at peaks).
    header, data = read_csv(tmp_path / "post" / "transfer_surface_base.csv")
    assert header == ["frequency_hz", "tf_x", "tf_z"] and note(tmp_path / "post" / "transfer_surface_base.csv").endswith("; raw")
    assert np.allclose(data[:, 0], f[1 : data.shape[0] + 1])
    exact = np.abs(1 + 0.5 * np.exp(-2j * np.pi * data[:, 0] * 0.002))
    assert np.max(np.abs(data[:, 1] / exact - 1)) < 1e-9 and np.max(np.abs(data[:, 2] / exact - 1)) < 1e-9

    post.post(tmp_path, smooth=40.0, figures=False)
    header, data = read_csv(tmp_path / "post" / "fourier_smoothed_base.csv")
    assert "Konno–Ohmachi b = 40" in note(tmp_path / "post" / "fourier_smoothed_base.csv")
    assert np.allclose(data[:, 1], spectra.konno_ohmachi(f, fas, 40.0, data[:, 0]), rtol=1e-8)
    header, data = read_csv(tmp_path / "post" / "transfer_surface_base.csv")
    assert "Konno–Ohmachi b = 40" in note(tmp_path / "post" / "transfer_surface_base.csv")
    _, smoothed = spectra.transfer_function(surface, base, 0.002, 40.0, data[:, 0])
    assert np.allclose(data[:, 1], smoothed, rtol=1e-8)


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
    r = cli("post", tmp_path, "--no-figures", "--tf", "base/surface", "--b", "30", "--damping", "0.02", "--start", "0.1")
    assert r.returncode == 0, r.stderr
    assert "start 0.1 s (given), damping 2 %" in r.stdout and "Konno–Ohmachi b = 30" in r.stdout
    assert "transfer_base_surface.csv" in r.stdout and "transfer_surface_base.csv" not in r.stdout
    r = cli("post", tmp_path, "--tf", "surface/roof")
    assert r.returncode == 2 and r.stderr.strip().splitlines() == ["exdem: error: --tf surface/roof: no sensor 'roof'; the run's sensors: base, surface"]
    r = cli("post", tmp_path, "--damping", "1.2")
    assert r.returncode == 2 and "--damping 1.2: the damping ratio is a fraction, 0 ≤ ζ < 1" in r.stderr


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


def seismic_run(folder, motions=True, dt=0.005, gravity=1.0, n=1024):
    """A run folder written by hand, as the engine would leave it: a gravity stage to t = 1 s (a
    vertical transient at every sensor, the roof settling 1 cm to one side), then shaking from
    `delay` on. base: noise horizontally, held vertically (az = 0 after gravity); ground = base;
    surface and roof: base filtered by a known FIR filter. summary.json: stages, sensors with
    heights (roof has drift_below = ground) and, when `motions`, the input motion's history."""
    rng = np.random.default_rng(5)
    t = np.arange(int(round(gravity / dt)) + n) * dt
    shaking = t >= gravity - 1e-12
    settle = np.where(shaking, 0.0, -9.81 * np.exp(-5 * t) * np.cos(40 * t))
    record = np.where(shaking, rng.normal(size=t.size), 0.0)
    record[-200:] = 0.0  # quiet at the end: the FIR filter's output is then a circular one too
    shifted = np.concatenate([[0.0], record[:-1]])
    ax = {"base": record, "ground": record, "surface": record + 0.5 * shifted, "roof": record - 0.3 * shifted}
    for name, a in ax.items():
        ux = np.cumsum(np.cumsum(a)) * dt * dt + (0.01 * np.minimum(t / gravity, 1.0) if name == "roof" else 0.0)
        az = settle + (0.0 if name in ("base", "ground") else 0.2 * a)
        rows = [HEADER] + [f"{ti!r},{u!r},0,0,0,{x!r},{z!r},0" for ti, u, x, z in zip(t.tolist(), ux.tolist(), a.tolist(), az.tolist())]
        (folder / f"sensor_{name}.csv").write_text("\n".join(rows) + "\n")
    summary = {
        "stages": [{"name": "gravity", "steps": 100, "end_time": gravity}, {"name": "shake", "steps": n, "end_time": t[-1]}],
        "sensors": [{"name": "base", "z": 0.0}, {"name": "ground", "z": 0.0}, {"name": "surface", "z": 10.0},
                    {"name": "roof", "z": 13.0, "drift_below": "ground"}],
    }  # fmt: skip
    if motions:
        delay = gravity + 10 * dt
        keep = t >= delay - 1e-12
        (folder / "motion_0.csv").write_text("time,acceleration\n" + "\n".join(f"{ti!r},{a!r}" for ti, a in zip(t[keep].tolist(), (2 * record[keep]).tolist())) + "\n")
        summary["motions"] = [{"field": "bc[0].motion", "source": "synthetic", "pga": 1.0, "delay": delay, "dt": dt, "history": "motion_0.csv"}]
    (folder / "summary.json").write_text(json.dumps(summary))
    return t, ax, settle


def test_start_defaults_to_the_record_after_a_gravity_stage(tmp_path):
    t, ax, settle = seismic_run(tmp_path, motions=False)
    written = post.post(tmp_path, tf=["surface/base"], figures=False)
    info = json.loads((tmp_path / "post" / "post.json").read_text())
    assert written[-1].name == "post.json"
    assert info["start_s"] == 1.0 and info["start_from"] == "the end of the first stage, gravity"
    assert info["smoothing"] == "raw" and info["damping"] == 0.05
    assert note(tmp_path / "post" / "spectra_surface.csv") == "start 1 s (the end of the first stage, gravity); damping 5 %"
    # The vertical spectrum is the shaking's, not the gravity transient's (it held 9.81 m/s² at t = 0).
    _, data = read_csv(tmp_path / "post" / "spectra_surface.csv")
    keep = t >= 1.0 - 1e-12
    ref = spectra.response_spectrum(0.2 * ax["surface"][keep], 0.005, data[:, 0])
    assert np.allclose(data[:, 7], ref.psa, rtol=1e-8)
    assert np.max(data[:, 7]) < 0.5 * np.max(spectra.response_spectrum(settle + 0.2 * ax["surface"], 0.005, data[:, 0]).psa)
    # summary.json's motions: the record's start (the delay) wins, and --start over both.
    seismic_run(tmp_path, motions=True)
    post.post(tmp_path, figures=False)
    info = json.loads((tmp_path / "post" / "post.json").read_text())
    assert info["start_s"] == pytest.approx(1.05) and info["start_from"] == "the record's start"
    post.post(tmp_path, start=0.5, figures=False)
    info = json.loads((tmp_path / "post" / "post.json").read_text())
    assert info["start_s"] == 0.5 and info["start_from"] == "given"
    (tmp_path / "summary.json").unlink()  # no summary: from t = 0, as before
    post.post(tmp_path, figures=False)
    assert json.loads((tmp_path / "post" / "post.json").read_text())["start_from"] == "t = 0"


def test_drift_is_zeroed_at_the_start(tmp_path):
    t, ax, _ = seismic_run(tmp_path, motions=False)
    post.post(tmp_path, figures=False)
    _, d = read_csv(tmp_path / "post" / "drift_roof.csv")
    keep = t >= 1.0 - 1e-12
    assert d[0, 0] == pytest.approx(1.0) and d[0, 1] == 0.0  # the roof's 1 cm of settling sway is not drift
    sway = np.cumsum(np.cumsum(ax["roof"] - ax["ground"])) * 0.005**2
    assert np.allclose(d[:, 1], (sway[keep] - sway[keep][0]) / 13.0, atol=1e-15)
    assert note(tmp_path / "post" / "drift_roof.csv").endswith("zeroed at the start")


def test_transfer_between_named_sensors_never_inf(tmp_path):
    t, ax, _ = seismic_run(tmp_path, motions=False)
    written = post.post(tmp_path, tf=["roof/ground", "surface/base"])
    names = {p.name for p in written}
    assert {"transfer_roof_ground.csv", "transfer_roof_ground.png", "transfer_surface_base.csv"} <= names
    _, data = read_csv(tmp_path / "post" / "transfer_roof_ground.csv")
    exact = np.abs(1 - 0.3 * np.exp(-2j * np.pi * data[:, 0] * 0.005))
    assert np.max(np.abs(data[:, 1] / exact - 1)) < 1e-9
    # ground and base are held vertically after gravity: the vertical ratio is NaN, stated, not inf.
    text = (tmp_path / "post" / "transfer_roof_ground.csv").read_text()
    assert "inf" not in text and np.isnan(data[:, 2]).all()
    assert "tf_z is NaN: the vertical acceleration of ground is ~0" in note(tmp_path / "post" / "transfer_roof_ground.csv")
    info = json.loads((tmp_path / "post" / "post.json").read_text())
    assert info["transfer"] == ["roof/ground", "surface/base"]
    assert any(n.startswith("transfer roof/ground: tf_z is NaN") for n in info["notes"])
    # Given --tf, the automatic surface/base is not added.
    names = {p.name for p in post.post(tmp_path, tf=["roof/ground"], figures=False)}
    assert "transfer_surface_base.csv" not in names
    with pytest.raises(InputError, match=r"^--tf roof/attic: no sensor 'attic'; the run's sensors: base, ground, roof, surface$"):
        post.post(tmp_path, tf=["roof/attic"])
    with pytest.raises(InputError, match=r"^--tf roof: give two sensor names"):
        post.post(tmp_path, tf=["roof"])


def test_damping_flag_and_the_input_motion_spectrum(tmp_path):
    t, ax, _ = seismic_run(tmp_path, motions=True)
    keep = t >= 1.05 - 1e-12
    written = post.post(tmp_path, damping=0.02)
    assert {"spectra_input_0.csv", "spectra_surface.png"} <= {p.name for p in written}
    header, data = read_csv(tmp_path / "post" / "spectra_surface.csv")
    ref = spectra.response_spectrum(ax["surface"][keep], 0.005, data[:, 0], damping=0.02)
    assert np.allclose(data[:, 3], ref.psa, rtol=1e-8)
    five = spectra.response_spectrum(ax["surface"][keep], 0.005, data[:, 0])
    assert np.max(ref.psa / five.psa) > 1.1  # less damping, higher peaks: the flag is used
    assert note(tmp_path / "post" / "spectra_surface.csv").startswith("start 1.05 s (the record's start); damping 2 %")
    header, data = read_csv(tmp_path / "post" / "spectra_input_0.csv")
    assert header == ["period_s", "sd_m", "psv_m_s", "psa_m_s2", "sa_m_s2"]
    assert np.allclose(data[:, 3], spectra.response_spectrum(2 * ax["base"][keep], 0.005, data[:, 0], damping=0.02).psa, rtol=1e-8)
    assert "input 0: bc[0].motion" in note(tmp_path / "post" / "spectra_input_0.csv")
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(InputError, match=r"^--damping .*: the damping ratio is a fraction, 0 ≤ ζ < 1"):
            post.post(tmp_path, damping=bad)
    (tmp_path / "motion_0.csv").unlink()  # a listed history that is not there: a note, no spectrum
    written = post.post(tmp_path, figures=False)
    assert "spectra_input_0.csv" not in {p.name for p in written}
    assert any("no history file motion_0.csv" in n for n in json.loads(written[-1].read_text())["notes"])


def write_frames(folder, times, centres, radius, displacement):
    """elements.pvd and vtk/frame_<k>.vtp as the engine writes them (points, point fields)."""
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk

    (folder / "vtk").mkdir()
    entries = []
    for k, (time, u) in enumerate(zip(times, displacement)):
        poly = vtk.vtkPolyData()
        points = vtk.vtkPoints()
        points.SetData(numpy_to_vtk(np.column_stack([centres + u, np.zeros(len(u))]), deep=True))
        poly.SetPoints(points)
        for name, values in (("displacement", np.column_stack([u, np.zeros(len(u))])), ("radius", radius)):
            array = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
            array.SetName(name)
            poly.GetPointData().AddArray(array)
        writer = vtk.vtkXMLPolyDataWriter()
        writer.SetFileName(str(folder / f"vtk/frame_{k}.vtp"))
        writer.SetInputData(poly)
        writer.Write()
        entries.append(f'<DataSet timestep="{time!r}" file="vtk/frame_{k}.vtp"/>')
    (folder / "elements.pvd").write_text('<VTKFile type="Collection"><Collection>' + "".join(entries) + "</Collection></VTKFile>\n")


def test_crack_map_and_animation(tmp_path):
    t = np.arange(400) * 0.005
    write_sensor(tmp_path, "top", t, np.sin(t), 0 * t)
    stages = [{"name": "gravity", "steps": 100, "end_time": 1.0}, {"name": "shake", "steps": 300, "end_time": t[-1]}]
    (tmp_path / "summary.json").write_text(json.dumps({"stages": stages}))
    written = post.post(tmp_path, animate=True)
    names = {p.name for p in written}
    assert "crack_map.png" not in names and "animation.gif" not in names
    notes = json.loads(written[-1].read_text())["notes"]
    assert "no elements_final.csv and links_final.csv: no crack map" in notes
    assert any(n.startswith("no VTK frames") for n in notes)

    x, z = np.meshgrid(np.arange(6) * 0.2, np.arange(4) * 0.2)
    centres = np.column_stack([x.ravel(), z.ravel()])
    rows = ["x,z,r,ux,uz,vx,vz,rotation,material,region"] + [f"{a},{b},0.1,0,0,0,0,0,0,0" for a, b in centres]
    (tmp_path / "elements_final.csv").write_text("\n".join(rows) + "\n")
    links = ["i,j,state,mode,time,x,z", "0,1,2,1,1.5,0.1,0", "1,2,2,2,1.6,0.3,0", "2,3,1,0,NaN,0.5,0", "3,4,0,0,NaN,0.7,0"]
    (tmp_path / "links_final.csv").write_text("\n".join(links) + "\n")
    radius = np.full(len(centres), 0.1)
    write_frames(tmp_path, [0.5, 1.0, 1.5, 2.0], centres, radius, [np.outer(np.full(len(centres), s), [1.0, 0.0]) for s in (0.0, 0.01, 0.02, 0.03)])
    written = post.post(tmp_path, animate=True)
    names = {p.name for p in written}
    assert {"crack_map.png", "animation.gif"} <= names
    assert (tmp_path / "post" / "crack_map.png").stat().st_size > 1000
    from PIL import Image

    with Image.open(tmp_path / "post" / "animation.gif") as gif:
        assert gif.n_frames == 3  # the frames at and after the start, t = 1 s
