"""Post-processing of a run's outputs (``exdem post DIR``): response spectra, Fourier spectra,
transfer functions between sensors, storey drift, the crack map and an animation, as CSV and PNG.

Everything starts at ``start``, by default where the record starts (:func:`default_start`), so a
gravity stage is left out: spectra, Fourier spectra and transfer functions use the rows from there
on, and drift is zeroed there (its value at the start subtracted). The start used and where it
came from, the damping and the smoothing are written into ``post.json`` and, as a ``#`` comment on
the second line, into every CSV (under the column names, so ``numpy.genfromtxt(names=True)`` and
``numpy.loadtxt(skiprows=1)`` read the files as before).

Each ``sensor_<name>.csv`` of a run (columns ``time, ux, uz, vx, vz, ax, az, rot``) gives two
acceleration records, horizontal ``ax`` and vertical ``az`` (m/s², absolute accelerations of the
sensor's elements). For each sensor and component:

* ``spectra_<name>.csv`` / ``.png`` — the response spectrum (SD, PSV, PSA, SA; damping ``damping``,
  5 % by default) of the sensor's acceleration taken as the input of a single-degree-of-freedom
  oscillator (for a sensor on a structure: its floor response spectrum),
  :func:`exdem.spectra.response_spectrum`. The figure also shows the spectra of the run's input
  motions (``summary.json`` ``"motions"``, each with its applied history), written as
  ``spectra_input_<k>.csv``;
* ``fourier_<name>.csv`` / ``.png`` — the Fourier amplitude spectrum at the FFT frequencies up to
  ``fmax``, raw; with ``smooth = b`` also ``fourier_smoothed_<name>.csv``, Konno–Ohmachi smoothed
  at log-spaced frequencies.

``transfer_<a>_<b>.csv`` / ``.png`` for each sensor pair of ``tf`` (default: ``surface``/``base``
when both exist): per component, the Fourier amplitude of ``a``'s acceleration over ``b``'s, raw at
the FFT frequencies or, with ``smooth``, each spectrum Konno–Ohmachi smoothed first, then divided.
Where the denominator is zero or nearly (a base held fixed vertically) the ratio is NaN, with a
note; never inf. On a rigid base the base sensor carries the input motion, so surface/base is the
site amplification |surface / input|.

Sensors with ``drift_below`` in the case: ``drift_<name>.csv`` and ``drift.png`` — the storey
drift ratio (u_x − u_x,below)/(z − z_below), heights from ``summary.json``. ``crack_map.png``: the
broken links of ``links_final.csv`` at their midpoints by failure mode over the final elements.
``animate``: ``animation.gif`` of the VTK frames from the start, coloured by |displacement| since.

Records sampled finer than ``1/(10 fmax)`` (an engine step is often microseconds) are resampled to
that step first (:meth:`exdem.motion.Motion.resampled`: anti-alias low-pass, linear interpolation).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ._core import InputError
from .motion import Motion
from .spectra import DEFAULT_PERIODS, fourier_amplitude, konno_ohmachi, response_spectrum

SENSOR_COLUMNS = ("time", "ux", "uz", "vx", "vz", "ax", "az", "rot")
COMPONENTS = (("x", "ax", "horizontal"), ("z", "az", "vertical"))
FOURIER_HEADER = ["frequency_hz", "fas_x_m_s", "fas_z_m_s"]
SMOOTHED_POINTS = 400
#: A denominator this small relative to the numerator (records) or to its own peak (spectra) is zero.
ZERO_DENOMINATOR = 1e-9
#: At most this many VTK frames go into the animation (evenly strided).
ANIMATION_FRAMES = 200
INPUT_STYLES = ("--", ":", "-.")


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


def _on_constant_step(path, t: np.ndarray, columns: dict, start: float, fmax: float, metadata=None) -> dict[str, Motion]:
    """``columns`` ({key: (values, component name)}, rows at times ``t`` of the file ``path``, data
    from line 2) as motions from ``start`` on, resampled to ``1/(10 fmax)`` when finer."""
    keep = np.flatnonzero(t >= start - 1e-12)
    if keep.size < 4:
        raise InputError(f"start = {start:g} s: fewer than 4 rows of {path} at or after it")
    t = t[keep]
    steps = np.diff(t)
    dt = (t[-1] - t[0]) / (t.size - 1)
    bad = np.flatnonzero(np.abs(steps - dt) > 1e-6 * dt)
    if not dt > 0 or bad.size:
        line = keep[bad[0] + 1] + 2 if bad.size else keep[0] + 2
        raise InputError(
            f"{path}:{line}: the history step is not constant from t = {t[0]:g} s on; "
            "post-process one stage at a time (start = its first time)"
        )
    target = 1.0 / (10.0 * fmax)
    out = {}
    for key, (values, name) in columns.items():
        m = Motion(dt, values[keep], name, {"source": str(path)} | (metadata or {}), t0=float(t[0]))
        out[key] = m.resampled(target) if dt < target * (1 - 1e-9) else m
    return out


def sensor_motions(path, start: float = 0.0, fmax: float = 50.0) -> dict[str, Motion]:
    """The horizontal (``x``) and vertical (``z``) accelerations of a sensor as motions on a
    constant step, from ``start`` on, resampled to ``1/(10 fmax)`` when finer."""
    cols = read_sensor(path)
    return _on_constant_step(path, cols["time"], {key: (cols[column], name) for key, column, name in COMPONENTS}, start, fmax)


def default_start(summary: dict) -> tuple[float, str]:
    """Where post-processing starts unless told, and why: the earliest record start (``delay``)
    of the run's ground motions; else, with two or more stages, the end of the first (a gravity
    stage); else 0."""
    delays = [float(m["delay"]) for m in summary.get("motions") or [] if m.get("delay") is not None]
    if delays:
        return min(delays), "the record's start"
    stages = summary.get("stages") or []
    if len(stages) >= 2 and stages[0].get("end_time") is not None:
        return float(stages[0]["end_time"]), f"the end of the first stage, {stages[0].get('name', '?')}"
    return 0.0, "t = 0"


def smoothing_label(smooth: float | None) -> str:
    return "raw" if smooth is None else f"Konno–Ohmachi b = {smooth:g}"


def _write_csv(path: Path, header: list[str], columns: list[np.ndarray], note: str) -> Path:
    # The note is a comment under the column names: genfromtxt(names=True) and loadtxt(skiprows=1) skip it.
    header_lines = ",".join(header) + "\n# " + note.replace("\n", " ")
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header_lines, comments="", fmt="%.9e")
    return path


def _read_columns(path: Path) -> dict[str, np.ndarray]:
    """A numeric CSV with one header line as {column: array} (empty arrays when it has no rows)."""
    lines = path.read_text().splitlines()
    header = [c.strip() for c in lines[0].split(",")] if lines else []
    try:
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2, comments="#") if len(lines) > 1 else np.empty((0, len(header)))
    except ValueError as e:
        raise InputError(f"{path}: {e}") from None
    if data.shape[1] != len(header):
        raise InputError(f"{path}: {data.shape[1]} columns; the header names {len(header)}")
    return {name: data[:, j] for j, name in enumerate(header)}


def _smoothing_centres(freq: np.ndarray, fmax: float) -> np.ndarray:
    lo = freq[1]
    hi = min(fmax, freq[-1])
    return np.geomspace(lo, hi, SMOOTHED_POINTS) if hi > lo else freq[1:2]


def _spectrum_table(periods, spec: dict) -> tuple[list[str], list[np.ndarray]]:
    """Columns of response spectra {component tag: ResponseSpectrum}; tag "" for one record."""
    header, columns = ["period_s"], [np.asarray(periods, dtype=float)]
    for k, s in spec.items():
        tag = f"_{k}" if k else ""
        header += [f"sd{tag}_m", f"psv{tag}_m_s", f"psa{tag}_m_s2", f"sa{tag}_m_s2"]
        columns += [s.sd, s.psv, s.psa, s.sa]
    return header, columns


def post(run_dir, out=None, start: float | None = None, fmax: float = 50.0, smooth: float | None = None, damping: float = 0.05,
         tf=None, periods=DEFAULT_PERIODS, figures: bool = True, animate: bool = False) -> list[Path]:  # fmt: skip
    """Post-process the run in ``run_dir`` (see the module's docstring) into ``out`` (default
    ``run_dir/post``); returns the paths written, ``post.json`` last.

    ``start``: first time used, s (default :func:`default_start`); ``smooth``: Konno–Ohmachi b of
    the Fourier spectra and transfer functions (default None: raw); ``damping``: of the response
    spectra, a fraction; ``tf``: sensor pairs ``"a/b"`` (or ``(a, b)``) for transfer functions
    (default: surface/base when both exist); ``figures``: PNG files (spectra, Fourier, transfer,
    drift, crack map); ``animate``: also ``animation.gif`` of the VTK frames."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"{run_dir}: no such run folder")
    if not (math.isfinite(fmax) and fmax > 0):
        raise InputError(f"--fmax {fmax:g}: must be positive (Hz)")
    if not (math.isfinite(damping) and 0 <= damping < 1):
        raise InputError(f"--damping {damping:g}: the damping ratio is a fraction, 0 ≤ ζ < 1 (0.05 for 5 %)")
    if smooth is not None and not (math.isfinite(smooth) and smooth > 0):
        raise InputError(f"--smooth {smooth:g}: the Konno–Ohmachi bandwidth b must be positive (40 is usual)")
    sensors = {p.stem[len("sensor_"):]: p for p in sorted(run_dir.glob("sensor_*.csv"))}
    if not sensors:
        raise InputError(f"{run_dir}: no sensor_*.csv files (does the case define sensors?)")
    pairs = _transfer_pairs(tf, sensors)
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    if start is None:
        start, start_from = default_start(summary)
    elif math.isfinite(start):
        start_from = "given"
    else:
        raise InputError(f"--start {start}: must be a time (s)")
    context = f"start {start:g} s ({start_from})"
    smoothing = smoothing_label(smooth)
    spectra_note = f"{context}; damping {100 * damping:g} %"
    out = Path(out) if out is not None else run_dir / "post"
    out.mkdir(parents=True, exist_ok=True)
    written, notes = [], []

    inputs = []
    for k, label, m in _input_motions(run_dir, summary, start, fmax, notes):
        s = response_spectrum(m.acceleration, m.dt, periods, damping)
        inputs.append((label, s))
        about = f"{label}, {m.metadata['record']}, peak {m.pga:.4g} m/s² from {m.t0:g} s"
        written.append(_write_csv(out / f"spectra_input_{k}.csv", *_spectrum_table(periods, {"": s}), f"{spectra_note}; {about}"))

    motions = {}
    for name, path in sensors.items():
        motions[name] = sensor_motions(path, start, fmax)
        spec = {k: response_spectrum(m.acceleration, m.dt, periods, damping) for k, m in motions[name].items()}
        written.append(_write_csv(out / f"spectra_{name}.csv", *_spectrum_table(periods, spec), spectra_note))

        fas = {k: fourier_amplitude(m.acceleration, m.dt) for k, m in motions[name].items()}
        freq = fas["x"][0]
        band = freq <= fmax
        raw = {k: a[band] for k, (_, a) in fas.items()}
        written.append(_write_csv(out / f"fourier_{name}.csv", FOURIER_HEADER, [freq[band], raw["x"], raw["z"]], f"{context}; raw"))
        smoothed = None
        if smooth is not None:
            centres = _smoothing_centres(freq, fmax)
            smoothed = (centres, {k: konno_ohmachi(f, a, smooth, centres) for k, (f, a) in fas.items()})
            written.append(_write_csv(out / f"fourier_smoothed_{name}.csv", FOURIER_HEADER, [centres, smoothed[1]["x"], smoothed[1]["z"]], f"{context}; {smoothing}"))  # fmt: skip
        if figures:
            written += _figures_sensor(out, name, spec, inputs, freq[band], raw, smoothed, damping, smoothing, context)
    written += _drifts(run_dir, out, summary, start, context, figures)
    for a, b in pairs:
        written += _transfer(out, a, b, motions, fmax, smooth, context, notes, figures)
    if figures:
        written += _crack_map(run_dir, out, notes)
    if animate:
        written += _animation(run_dir, out, start, notes)
    record = {
        "start_s": start, "start_from": start_from, "damping": damping, "smoothing": smoothing, "fmax_hz": fmax,
        "transfer": [f"{a}/{b}" for a, b in pairs], "inputs": [label for label, _ in inputs], "notes": notes,
    }  # fmt: skip
    (out / "post.json").write_text(json.dumps(record, indent=2, ensure_ascii=False) + "\n")
    return written + [out / "post.json"]


def _transfer_pairs(tf, sensors) -> list[tuple[str, str]]:
    """The (numerator, denominator) sensor pairs of the transfer functions: ``tf`` as given, each
    ``"a/b"`` or ``(a, b)``; without it surface/base when both exist."""
    if not tf:
        return [("surface", "base")] if {"surface", "base"} <= set(sensors) else []
    pairs = []
    for item in [tf] if isinstance(tf, str) else tf:
        pair = tuple(item.split("/")) if isinstance(item, str) else tuple(item)
        label = "/".join(map(str, pair))
        if len(pair) != 2 or not all(pair):
            raise InputError(f"--tf {label}: give two sensor names, numerator/denominator (e.g. surface/base)")
        missing = [n for n in pair if n not in sensors]
        if missing:
            raise InputError(f"--tf {label}: no sensor {missing[0]!r}; the run's sensors: {', '.join(sensors)}")
        pairs.append(pair)
    return pairs


def _transfer(out, a, b, motions, fmax, smooth, context, notes, figures) -> list[Path]:
    """``transfer_<a>_<b>.csv`` (and ``.png``): |FAS(a)| / |FAS(b)| per component, raw at the FFT
    frequencies in (0, fmax] or Konno–Ohmachi smoothed each, then divided. NaN where ``b``'s
    amplitude is ~0 (a whole component when its record is ~0, as for a base held vertically)."""
    num, den = motions[a], motions[b]
    if num["x"].npts != den["x"].npts or not math.isclose(num["x"].dt, den["x"].dt, rel_tol=1e-9):
        raise InputError(f"sensors {a} and {b}: histories differ in length or step; they must come from one run")
    ratios, said = {}, []
    for key, _, label in COMPONENTS:
        f, fa = fourier_amplitude(num[key].acceleration, num[key].dt)
        _, fb = fourier_amplitude(den[key].acceleration, den[key].dt)
        if smooth is None:
            band = (f > 0) & (f <= max(fmax, f[1]))  # the lowest frequency at least, as _smoothing_centres
            freq, fa, fb = f[band], fa[band], fb[band]
        else:
            freq = _smoothing_centres(f, fmax)
            fa, fb = konno_ohmachi(f, fa, smooth, freq), konno_ohmachi(f, fb, smooth, freq)
        peak = float(np.abs(den[key].acceleration).max())
        if peak == 0 or peak <= ZERO_DENOMINATOR * np.abs(num[key].acceleration).max():
            ratios[key] = np.full(freq.size, np.nan)
            said.append(f"tf_{key} is NaN: the {label} acceleration of {b} is ~0 (peak {peak:.3g} m/s², a held dof?)")
            continue
        small = fb <= ZERO_DENOMINATOR * fb.max()
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = fa / fb
        ratio[small | ~np.isfinite(ratio)] = np.nan
        ratios[key] = ratio
        if small.any():
            said.append(f"tf_{key} is NaN at {int(small.sum())} frequencies where the {label} amplitude of {b} is ~0")
    notes += [f"transfer {a}/{b}: {s}" for s in said]
    note = "; ".join([context, smoothing_label(smooth)] + said)
    path = _write_csv(out / f"transfer_{a}_{b}.csv", ["frequency_hz", "tf_x", "tf_z"], [freq, ratios["x"], ratios["z"]], note)
    return [path, _figure_transfer(out, a, b, freq, ratios, smoothing_label(smooth), context)] if figures else [path]


def _input_motions(run_dir: Path, summary: dict, start: float, fmax: float, notes: list) -> list[tuple[int, str, Motion]]:
    """The run's input motions as applied (``summary.json`` ``"motions"``, each with a history
    CSV ``time,acceleration``) from the start to the end of the run: (index, label, motion)."""
    stages = summary.get("stages") or []
    end = float(stages[-1].get("end_time", math.inf)) if stages else math.inf
    out = []
    for k, m in enumerate(summary.get("motions") or []):
        label = f"input {k}: {m.get('field', '?')}"
        path = run_dir / m["history"] if m.get("history") else None
        if path is None or not path.is_file():
            notes.append(f"{label}: no history file {m.get('history') or ''} in the run folder; its spectrum is left out")
            continue
        cols = _read_columns(path)
        if list(cols)[:2] != ["time", "acceleration"]:
            raise InputError(f"{path}:1: input history header must be time,acceleration")
        # Before its delay the input is zero (its table steps up there), which adds nothing to a
        # spectrum, so its rows start at the delay at the earliest; after the run's end the model
        # felt none of it.
        first = max(start, float(m.get("delay") or 0.0))
        felt = cols["time"] <= end + 1e-9
        if np.count_nonzero(felt & (cols["time"] >= first - 1e-12)) < 4:
            notes.append(f"{label}: fewer than 4 samples of its history between {first:g} s and the run's end; its spectrum is left out")
            continue
        columns = {"a": (cols["acceleration"][felt], label)}
        record = {"record": m.get("record") or m.get("source") or "?"}
        out.append((k, label, _on_constant_step(path, cols["time"][felt], columns, first, fmax, record)["a"]))
    return out


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _figures_sensor(out, name, spec, inputs, freq, raw, smoothed, damping, smoothing, context) -> list[Path]:
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    curves = [(spec[k], label, {}) for k, _, label in COMPONENTS]
    curves += [(s, label, {"color": "k", "ls": INPUT_STYLES[i % len(INPUT_STYLES)], "lw": 0.9}) for i, (label, s) in enumerate(inputs)]
    for ax, (attr, ylabel) in zip(axes, (("psa", "PSA (m/s²)"), ("psv", "PSV (m/s)"), ("sd", "SD (m)"))):
        for s, label, style in curves:
            if np.any(getattr(s, attr) > 0):  # a held component has no spectrum to draw on log axes
                ax.loglog(s.periods, getattr(s, attr), label=label, **style)
        ax.set_xlabel("period (s)")
        ax.set_ylabel(ylabel)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=8)
    fig.suptitle(f"sensor {name}: {100 * damping:g} %-damped response spectra; {context}")
    p1 = out / f"spectra_{name}.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    positive = freq > 0
    for k, _, label in COMPONENTS:
        if not np.any(raw[k][positive] > 0):
            continue
        if smoothed is None:
            ax.loglog(freq[positive], raw[k][positive], lw=0.6, label=f"{label}, raw")
        else:
            line = ax.loglog(freq[positive], raw[k][positive], lw=0.5, alpha=0.4)[0]
            ax.loglog(smoothed[0], smoothed[1][k], color=line.get_color(), label=f"{label}, {smoothing}")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("Fourier amplitude (m/s)")
    ax.set_title(f"sensor {name}: Fourier amplitude spectra ({smoothing})\n{context}", fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    p2 = out / f"fourier_{name}.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    return [p1, p2]


def _figure_transfer(out, a, b, freq, ratios, smoothing, context) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    for k, _, label in COMPONENTS:
        if np.isfinite(ratios[k]).any():
            ax.semilogx(freq, ratios[k], label=label)
        else:
            ax.plot([], [], label=f"{label}: none ({b} ~0)")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"|{a}| / |{b}|")
    ax.set_title(f"Transfer function {a}/{b} ({smoothing})\n{context}", fontsize=10)
    ax.legend()
    p = out / f"transfer_{a}_{b}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def _drifts(run_dir: Path, out: Path, summary: dict, start: float, context: str, figures: bool) -> list[Path]:
    """Storey drift ratios (u_x − u_x,below)/(z − z_below) of the sensors that name a
    ``drift_below`` in the case, from the run's summary (reference heights) and histories, from
    the start on and zeroed there."""
    sensors = {s["name"]: s for s in summary.get("sensors", [])}
    pairs = [(name, s["drift_below"]) for name, s in sensors.items() if s.get("drift_below")]
    written = []
    drifts = {}
    for name, below in pairs:
        top, bottom = read_sensor(run_dir / f"sensor_{name}.csv"), read_sensor(run_dir / f"sensor_{below}.csv")
        t = top["time"]
        ratio = (top["ux"] - bottom["ux"]) / (sensors[name]["z"] - sensors[below]["z"])
        # Drift caused by the record: what the storey had at the start (e.g. sway under gravity) is taken off.
        ratio = ratio - np.interp(start, t, ratio)
        keep = t >= start - 1e-12
        drifts[name] = (t[keep], ratio[keep], below)
        written.append(_write_csv(out / f"drift_{name}.csv", ["time_s", "drift_ratio"], [t[keep], ratio[keep]], f"{context}; zeroed at the start"))
    if figures and drifts:
        plt = _pyplot()
        fig, ax = plt.subplots(figsize=(7, 3.6), constrained_layout=True)
        for name, (t, r, below) in drifts.items():
            ax.plot(t, 100 * r, lw=0.8, label=f"{name} over {below}: peak {100 * np.abs(r).max():.2f} %")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("drift ratio since the start (%)")
        ax.set_title(context, fontsize=10)
        ax.legend()
        path = out / "drift.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def _model_axes(lo: np.ndarray, hi: np.ndarray, width: float = 9.0):
    """A figure and axes at true aspect over the box ``lo``–``hi`` (x, z), with units."""
    plt = _pyplot()
    span = np.maximum(hi - lo, 1e-12)
    fig, ax = plt.subplots(figsize=(width, float(np.clip(width * span[1] / span[0], 2.0, width)) + 1.2), constrained_layout=True)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    return plt, fig, ax


def _discs(ax, centres: np.ndarray, radii: np.ndarray, **style):
    """Elements as discs of their true radii, one collection (moved per frame by set_offsets)."""
    from matplotlib.collections import EllipseCollection

    d = 2 * np.asarray(radii)
    discs = EllipseCollection(d, d, np.zeros(d.size), units="xy", offsets=centres, offset_transform=ax.transData, **style)
    ax.add_collection(discs, autolim=False)
    return discs


def _crack_map(run_dir: Path, out: Path, notes: list) -> list[Path]:
    """``crack_map.png``: broken links at their midpoints, coloured by failure mode, and damaged
    links, over the elements at their final positions (light grey)."""
    from .plots import DAMAGED_COLOUR, MODE_COLOURS

    if not ((run_dir / "elements_final.csv").is_file() and (run_dir / "links_final.csv").is_file()):
        notes.append("no elements_final.csv and links_final.csv: no crack map")
        return []
    e = _read_columns(run_dir / "elements_final.csv")
    links = _read_columns(run_dir / "links_final.csv")
    centres = np.column_stack([e["x"], e["z"]])
    if centres.size == 0:
        notes.append("elements_final.csv has no elements: no crack map")
        return []
    if "x" in links:
        mid = np.column_stack([links["x"], links["z"]])
    else:  # runs from before links_final.csv had midpoints: from the final element positions
        mid = 0.5 * (centres[links["i"].astype(int)] + centres[links["j"].astype(int)])
    pad = e["r"].max()
    plt, fig, ax = _model_axes(centres.min(0) - pad, centres.max(0) + pad)
    _discs(ax, centres, e["r"], facecolor="0.88", edgecolor="none")
    groups = [(links["state"] == 1, DAMAGED_COLOUR, "damaged")]
    groups += [((links["state"] == 2) & (links["mode"] == m), c, f"broken in {n}") for (m, c), n in zip(MODE_COLOURS.items(), ("tension", "shear"))]
    # Marker area about that of an element on the page, within readable bounds.
    marker = float(np.clip(3000.0 / math.sqrt(len(centres)), 2.0, 16.0))
    for sel, colour, label in groups:
        if sel.any():
            ax.scatter(mid[sel, 0], mid[sel, 1], s=marker, c=colour, linewidths=0, label=f"{label} ({int(sel.sum())})")
    if any(sel.any() for sel, _, _ in groups):
        ax.legend(loc="upper right", fontsize=8)
    counts = ", ".join(f"{int(sel.sum())} {label}" for sel, _, label in groups)
    ax.set_title(f"crack map at the end of the run (link midpoints): {counts}", fontsize=10)
    path = out / "crack_map.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def _animation(run_dir: Path, out: Path, start: float, notes: list) -> list[Path]:
    """``animation.gif``: the VTK frames from the start on (at most ANIMATION_FRAMES, evenly
    strided), elements coloured by the magnitude of their displacement since the start."""
    from matplotlib.animation import FuncAnimation, PillowWriter  # pillow is a dependency of matplotlib

    frames = read_frames(run_dir, ("displacement", "radius")) if (run_dir / "elements.pvd").is_file() else []
    times = np.array([t for t, _, _ in frames])
    first = int(np.searchsorted(times, start - 1e-9))
    if first == len(frames):
        notes.append(f"no VTK frames (elements.pvd) at or after the start, {start:g} s: no animation")
        return []
    u = [f["displacement"] for _, _, f in frames]
    if first == 0:
        ref = u[0]
    else:  # the displacement at the start, between the frames either side of it
        w = (start - times[first - 1]) / (times[first] - times[first - 1])
        ref = (1 - w) * u[first - 1] + w * u[first]
    shown = list(range(first, len(frames), max(1, math.ceil((len(frames) - first) / ANIMATION_FRAMES))))
    magnitude = {k: np.linalg.norm(u[k] - ref, axis=1) for k in shown}
    points = np.concatenate([frames[k][1] for k in shown])
    pad = max(frames[k][2]["radius"].max() for k in shown)
    plt, fig, ax = _model_axes(points.min(0) - pad, points.max(0) + pad, width=8.0)
    discs = _discs(ax, frames[first][1], frames[first][2]["radius"], cmap="viridis", edgecolor="none")
    discs.set_clim(0, max(m.max() for m in magnitude.values()) or 1.0)
    fig.colorbar(discs, ax=ax, label="|displacement since the start| (m)")

    def draw(n):
        t, x, _ = frames[shown[n]]
        discs.set_offsets(x)
        discs.set_array(magnitude[shown[n]])
        ax.set_title(f"t = {t:.3f} s ({t - start:.3f} s after the start)", fontsize=10)

    path = out / "animation.gif"
    FuncAnimation(fig, draw, frames=len(shown)).save(path, writer=PillowWriter(fps=10), dpi=80)
    plt.close(fig)
    return [path]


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
