"""Post-processing of a run's sensor histories: response spectra, Fourier spectra, and the
surface/base transfer function, as CSV and PNG (``exdem post DIR``).

Each ``sensor_<name>.csv`` of a run (columns ``time, ux, uz, vx, vz, ax, az, rot``) gives two
acceleration records, horizontal ``ax`` and vertical ``az`` (m/s², as the sensor recorded them —
absolute accelerations of the sensor's elements). For each sensor and component:

* ``spectra_<name>.csv`` / ``.png`` — the 5 %-damped response spectrum (SD, PSV, PSA, SA) of the
  sensor's acceleration taken as the input of a single-degree-of-freedom oscillator (for a
  sensor on a structure this is its floor response spectrum), :func:`exdem.spectra.response_spectrum`;
* ``fourier_<name>.csv`` — the Fourier amplitude spectrum at the FFT frequencies up to ``fmax``;
  ``fourier_smoothed_<name>.csv`` and ``fourier_<name>.png`` — Konno–Ohmachi smoothed (b = 40) at
  log-spaced frequencies.

Sensors with ``drift_below`` in the case: ``drift_<name>.csv`` and ``drift.png`` — the storey
drift ratio (u_x − u_x,below)/(z − z_below) with the heights from ``summary.json``.

When the run has sensors named ``surface`` and ``base``: ``transfer_surface_base.csv`` / ``.png``
— for each component, the Konno–Ohmachi-smoothed amplitude spectrum of the surface acceleration
divided by that of the base acceleration (smooth each, then divide;
:func:`exdem.spectra.transfer_function`). On a rigid base the base sensor carries the input
motion, so this is the site amplification |surface / input|.

Records sampled finer than ``1/(10 fmax)`` (an engine step is often microseconds) are resampled to
that step first (:meth:`exdem.motion.Motion.resampled`: anti-alias low-pass, linear
interpolation); ``start`` drops the rows before a time (e.g. a gravity stage).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ._core import InputError
from .motion import Motion
from .spectra import DEFAULT_PERIODS, fourier_amplitude, konno_ohmachi, response_spectrum, transfer_function

SENSOR_COLUMNS = ("time", "ux", "uz", "vx", "vz", "ax", "az", "rot")
COMPONENTS = (("x", "ax", "horizontal"), ("z", "az", "vertical"))
SMOOTHED_POINTS = 400


def read_sensor(path) -> dict[str, np.ndarray]:
    """The columns of a sensor history as arrays (the motion columns first, then any law fields
    such as strains and stresses); errors name the file and the line."""
    path = Path(path)
    lines = path.read_text().splitlines()
    header = tuple(c.strip() for c in lines[0].split(",")) if lines else ()
    if header[: len(SENSOR_COLUMNS)] != SENSOR_COLUMNS:
        raise InputError(f"{path}:1: sensor history header must start with {','.join(SENSOR_COLUMNS)}")
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        cols = line.split(",")
        if len(cols) != len(header):
            raise InputError(f"{path}:{k}: {len(cols)} columns; expected {len(header)}")
        try:
            rows.append([float(c) for c in cols])
        except ValueError:
            raise InputError(f"{path}:{k}: a value is not a number: {line.strip()!r}") from None
    if len(rows) < 4:
        raise InputError(f"{path}: {len(rows)} rows; spectra need at least 4")
    data = np.asarray(rows)
    return {name: data[:, j] for j, name in enumerate(header)}


def sensor_motions(path, start: float = 0.0, fmax: float = 50.0) -> dict[str, Motion]:
    """The horizontal (``x``) and vertical (``z``) accelerations of a sensor as motions on a
    constant step, from ``start`` on, resampled to ``1/(10 fmax)`` when finer."""
    cols = read_sensor(path)
    keep = np.flatnonzero(cols["time"] >= start - 1e-12)
    if keep.size < 4:
        raise InputError(f"start = {start}: fewer than 4 rows of {path} at or after it")
    t = cols["time"][keep]
    steps = np.diff(t)
    dt = (t[-1] - t[0]) / (t.size - 1)
    bad = np.flatnonzero(np.abs(steps - dt) > 1e-6 * dt)
    if not dt > 0 or bad.size:
        line = keep[bad[0] + 1] + 2 if bad.size else keep[0] + 2
        raise InputError(
            f"{path}:{line}: the history step is not constant from t = {t[0]:g} s on; "
            "post-process one stage at a time (start = its first time)"
        )
    out = {}
    for key, column, name in COMPONENTS:
        m = Motion(dt, cols[column][keep], name, {"source": str(path)}, t0=float(t[0]))
        target = 1.0 / (10.0 * fmax)
        out[key] = m.resampled(target) if dt < target * (1 - 1e-9) else m
    return out


def _write_csv(path: Path, header: list[str], columns: list[np.ndarray]) -> Path:
    data = np.column_stack(columns)
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.9e")
    return path


def _smoothing_centres(freq: np.ndarray, fmax: float) -> np.ndarray:
    lo = freq[1]
    hi = min(fmax, freq[-1])
    return np.geomspace(lo, hi, SMOOTHED_POINTS) if hi > lo else freq[1:2]


def post(run_dir, out=None, start: float = 0.0, fmax: float = 50.0, b: float = 40.0, periods=DEFAULT_PERIODS, figures: bool = True) -> list[Path]:
    """Write spectra (and the surface/base transfer function) of every ``sensor_*.csv`` in
    ``run_dir`` into ``out`` (default ``run_dir/post``); returns the paths written."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"{run_dir}: no such run folder")
    if not (math.isfinite(fmax) and fmax > 0):
        raise InputError(f"fmax = {fmax}: must be positive")
    sensors = sorted(run_dir.glob("sensor_*.csv"))
    if not sensors:
        raise InputError(f"{run_dir}: no sensor_*.csv files (does the case define sensors?)")
    out = Path(out) if out is not None else run_dir / "post"
    out.mkdir(parents=True, exist_ok=True)
    written = []
    motions = {}
    for path in sensors:
        name = path.stem[len("sensor_"):]
        motions[name] = sensor_motions(path, start, fmax)
        spec = {k: response_spectrum(m.acceleration, m.dt, periods) for k, m in motions[name].items()}
        header, columns = ["period_s"], [np.asarray(periods, dtype=float)]
        for k, s in spec.items():
            header += [f"sd_{k}_m", f"psv_{k}_m_s", f"psa_{k}_m_s2", f"sa_{k}_m_s2"]
            columns += [s.sd, s.psv, s.psa, s.sa]
        written.append(_write_csv(out / f"spectra_{name}.csv", header, columns))

        fas = {k: fourier_amplitude(m.acceleration, m.dt) for k, m in motions[name].items()}
        freq = fas["x"][0]
        band = freq <= fmax
        written.append(_write_csv(out / f"fourier_{name}.csv", ["frequency_hz", "fas_x_m_s", "fas_z_m_s"],
                                  [freq[band], fas["x"][1][band], fas["z"][1][band]]))  # fmt: skip
        centres = _smoothing_centres(freq, fmax)
        smooth = {k: konno_ohmachi(f, a, b, centres) for k, (f, a) in fas.items()}
        written.append(_write_csv(out / f"fourier_smoothed_{name}.csv", ["frequency_hz", "fas_x_m_s", "fas_z_m_s"],
                                  [centres, smooth["x"], smooth["z"]]))  # fmt: skip
        if figures:
            written += _figures_sensor(out, name, spec, freq[band], {k: v[1][band] for k, v in fas.items()}, centres, smooth, b)
    written += _drifts(run_dir, out, start, figures)
    if "surface" in motions and "base" in motions:
        s, r = motions["surface"], motions["base"]
        if s["x"].npts != r["x"].npts or not math.isclose(s["x"].dt, r["x"].dt, rel_tol=1e-9):
            raise InputError("sensors surface and base: histories differ in length or step; they must come from one run")
        centres = _smoothing_centres(fourier_amplitude(s["x"].acceleration, s["x"].dt)[0], fmax)
        tf = {k: transfer_function(s[k].acceleration, r[k].acceleration, s[k].dt, b, centres)[1] for k in ("x", "z")}
        written.append(_write_csv(out / "transfer_surface_base.csv", ["frequency_hz", "tf_x", "tf_z"], [centres, tf["x"], tf["z"]]))
        if figures:
            written.append(_figure_transfer(out, centres, tf, b))
    return written


def _figures_sensor(out, name, spec, freq, fas, centres, smooth, b) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    for k, label in (("x", "horizontal"), ("z", "vertical")):
        s = spec[k]
        for ax, values, ylabel in zip(axes, (s.psa, s.psv, s.sd), ("PSA (m/s²)", "PSV (m/s)", "SD (m)")):
            ax.loglog(s.periods, values, label=label)
            ax.set_xlabel("period (s)")
            ax.set_ylabel(ylabel)
    axes[0].legend()
    fig.suptitle(f"sensor {name}: 5 %-damped response spectra")
    p1 = out / f"spectra_{name}.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    for k, label in (("x", "horizontal"), ("z", "vertical")):
        positive = freq > 0
        line = ax.loglog(freq[positive], fas[k][positive], lw=0.5, alpha=0.4)[0]
        ax.loglog(centres, smooth[k], color=line.get_color(), label=f"{label}, Konno–Ohmachi b = {b:g}")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("Fourier amplitude (m/s)")
    ax.set_title(f"sensor {name}: Fourier amplitude spectra")
    ax.legend()
    p2 = out / f"fourier_{name}.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    return [p1, p2]


def _figure_transfer(out, centres, tf, b) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    ax.semilogx(centres, tf["x"], label="horizontal")
    ax.semilogx(centres, tf["z"], label="vertical")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|surface| / |base| (smoothed)")
    ax.set_title(f"Transfer function surface/base (Konno–Ohmachi b = {b:g})")
    ax.legend()
    p = out / "transfer_surface_base.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def _drifts(run_dir: Path, out: Path, start: float, figures: bool) -> list[Path]:
    """Storey drift ratios (u_x − u_x,below)/(z − z_below) of the sensors that name a
    ``drift_below`` in the case, from the run's summary (reference heights) and histories."""
    import json

    summary_path = run_dir / "summary.json"
    if not summary_path.is_file():
        return []
    sensors = {s["name"]: s for s in json.loads(summary_path.read_text()).get("sensors", [])}
    pairs = [(name, s["drift_below"]) for name, s in sensors.items() if s.get("drift_below")]
    written = []
    drifts = {}
    for name, below in pairs:
        top, bottom = read_sensor(run_dir / f"sensor_{name}.csv"), read_sensor(run_dir / f"sensor_{below}.csv")
        keep = top["time"] >= start
        height = sensors[name]["z"] - sensors[below]["z"]
        ratio = (top["ux"] - bottom["ux"]) / height
        drifts[name] = (top["time"][keep], ratio[keep], below)
        written.append(_write_csv(out / f"drift_{name}.csv", ["time_s", "drift_ratio"], [top["time"][keep], ratio[keep]]))
    if figures and drifts:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 3.6), constrained_layout=True)
        for name, (t, r, below) in drifts.items():
            ax.plot(t, 100 * r, lw=0.8, label=f"{name} over {below}: peak {100 * np.abs(r).max():.2f} %")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("drift ratio (%)")
        ax.legend()
        path = out / "drift.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def read_frames(run_dir, fields=("radius",)) -> list[tuple[float, np.ndarray, dict]]:
    """Every VTK frame of a run (from ``elements.pvd``): ``(time, centres (n, 2), {field: array})``
    with the requested point fields (vectors as (n, 2)). Needs the ``vtk`` package."""
    import xml.etree.ElementTree as ET

    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    run_dir = Path(run_dir)
    frames = []
    for entry in ET.parse(run_dir / "elements.pvd").getroot().iter("DataSet"):
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(str(run_dir / entry.get("file")))
        reader.Update()
        poly = reader.GetOutput()
        data = poly.GetPointData()
        values = {}
        for name in fields:
            array = data.GetArray(name)
            if array is None:
                raise InputError(f"{run_dir / entry.get('file')}: no point field {name!r}")
            a = vtk_to_numpy(array)
            values[name] = a[:, :2] if a.ndim == 2 else a
        points = vtk_to_numpy(poly.GetPoints().GetData())[:, :2]
        frames.append((float(entry.get("timestep")), points, values))
    return frames
