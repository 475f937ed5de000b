"""Case documents: TOML files or Python dicts with the same keys (see docs/case-format.md).

Ground motions named in a case (``motion = {...}`` in a ``[[bc]]``, ``input_x_motion`` /
``input_z_motion`` in an ``[[absorbing]]``) are read and processed here, with
:mod:`exdem.motion`, and handed to the engine as time tables, with a description of each under
the top-level key ``motions`` that the engine copies into summary.json. Every key of a motion
spec is checked here with a one-line :class:`InputError` ``<field> = <value>: <rule>``, so a
malformed spec never reaches numpy or the readers as a traceback.
"""

from __future__ import annotations

import contextlib
import datetime
import difflib
import json
import math
import os
import re
import stat
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path, PurePath
from typing import Any, Mapping

import numpy as np

from ._core import InputError
from .motion import UNITS

# In the order the processing runs (the documented table's order).
MOTION_KEYS = ("fema_p695", "component", "file", "unit", "baseline", "bandpass", "start", "duration", "pga", "scale", "delay")
BASELINES = ("polynomial", "linear", "mean", "none")
MOTION_EXAMPLE = '{ fema_p695 = 1111, component = "a", pga = "0.3g" }'
# A case file larger than this is refused before it is read (the largest example is 6 kB; a case
# with long inline tables of a record stays far below it).
MAX_CASE_BYTES = 64 * 2**20
# Sensor names become file names (sensor_<name>.csv, spectra_<name>.csv, ...): no path separator,
# no control character, and short enough for a file name of 255 bytes with its prefix.
MAX_SENSOR_NAME_BYTES = 100
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def _plain(value: Any) -> Any:
    """numpy arrays and scalars → lists and floats, so a dict case serialises to JSON."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, PurePath):  # file = Path(...) in a dict case
        return str(value)
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _bad(field: str, value: Any, rule: str) -> InputError:
    """The one-line error of every motion field: ``field = value: rule``."""
    from .motion import show

    return InputError(_one_line(f"{field} = {show(value)}: {rule}"))


def _number(spec: Mapping[str, Any], key: str, field: str, rule: str, ok) -> float:
    """``spec[key]`` as a float: a finite number (not a bool, not a string) that passes ``ok``."""
    value = spec[key]
    if not (_finite(value) and ok(float(value))):
        raise _bad(f"{field}.{key}", value, rule)
    return float(value)


def _finite(value: Any) -> bool:
    """A finite number (not a bool, not a string, not an integer beyond the float range)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an integer of 309 digits or more
        return False


def _rsn(value: Any, field: str) -> int:
    """A FEMA P695 record number: an integer, or a string "953" / "RSN953" / "RSN 953"."""
    from .motion import fema_p695_records

    rule = 'must be a record number (RSN) of the FEMA P695 sets, an integer such as 1111 or a string "RSN1111"'
    if isinstance(value, int) and not isinstance(value, bool):
        rsn = value
    elif isinstance(value, str) and re.fullmatch(r"\s*(rsn\s*)?\d{1,9}\s*", value, re.I):
        rsn = int(re.sub(r"\D", "", value))
    else:
        raise _bad(f"{field}.fema_p695", value, rule)
    known = sorted(r["rsn"] for r in fema_p695_records())
    if rsn not in known:
        raise _bad(f"{field}.fema_p695", value, f"not a record of the FEMA P695 sets; known RSNs: {', '.join(map(str, known))}")
    return rsn


def _check_spec(spec: Any, field: str) -> None:
    """Everything about a motion spec that can be judged before its record is read."""
    if not isinstance(spec, Mapping):
        raise _bad(field, spec, f"must be a table such as {MOTION_EXAMPLE}")
    for key in spec:
        if key not in MOTION_KEYS:
            close = difflib.get_close_matches(str(key), MOTION_KEYS, n=1, cutoff=0.6)
            hint = f"did you mean `{close[0]}`?" if close else f"accepted keys: {', '.join(MOTION_KEYS)}"
            raise _bad(f"{field}.{key}", spec[key], f"unknown key; {hint}")
    if ("fema_p695" in spec) == ("file" in spec):
        raise _bad(field, dict(spec), 'give exactly one source, fema_p695 = RSN or file = "path"')
    if "component" in spec:
        if "file" in spec:
            raise _bad(f"{field}.component", spec["component"], "applies to fema_p695 records only; a record file holds one component")
        if spec["component"] not in ("a", "b"):
            raise _bad(f"{field}.component", spec["component"], 'must be "a" or "b" (the record\'s two horizontal components)')
    if "file" in spec:
        if not isinstance(spec["file"], str) or not spec["file"].strip():
            raise _bad(f"{field}.file", spec["file"], "must be the path of a record file (K-NET, .AT2 or .csv), relative to the case file")
        is_csv = Path(spec["file"]).suffix.lower() == ".csv"
        if "unit" in spec and not is_csv:
            raise _bad(f"{field}.unit", spec["unit"], "only a .csv record takes a unit (K-NET and .AT2 files state theirs)")
        if is_csv and "unit" not in spec:
            raise InputError(f"{field}.unit = (missing): a .csv record needs the unit of its accelerations: g, gal, cm/s2 or m/s2")
    if "unit" in spec:
        if "fema_p695" in spec:
            raise _bad(f"{field}.unit", spec["unit"], "applies to .csv record files only (FEMA P695 records are read in g)")
        if not isinstance(spec["unit"], str) or spec["unit"].replace("²", "2").lower() not in UNITS:
            raise _bad(f"{field}.unit", spec["unit"], f"must be one of {', '.join(UNITS)}")
    if "baseline" in spec and spec["baseline"] not in BASELINES:
        raise _bad(f"{field}.baseline", spec["baseline"], f"must be one of {', '.join(BASELINES)}")
    if "bandpass" in spec:
        band = spec["bandpass"]
        rule = "must be [f_low, f_high] in Hz, two numbers >= 0 with f_low < f_high (0 for no limit on that side)"
        if not (isinstance(band, (list, tuple)) and len(band) == 2):
            raise _bad(f"{field}.bandpass", band, rule)
        if not all(_finite(f) and f >= 0 for f in band):
            raise _bad(f"{field}.bandpass", band, rule)
        low, high = band
        if low == 0 and high == 0:
            raise _bad(f"{field}.bandpass", band, "filters nothing; give a corner or leave bandpass out")
        if low > 0 and high > 0 and not low < high:
            raise _bad(f"{field}.bandpass", band, "the low corner must be below the high corner")
    if "start" in spec:
        _number(spec, "start", field, "must be a number >= 0 (s, on the record's clock)", lambda x: x >= 0)
    if "duration" in spec:
        _number(spec, "duration", field, "must be a number > 0 (s)", lambda x: x > 0)
    if "pga" in spec and "scale" in spec:
        raise _bad(f"{field}.scale", spec["scale"], "give either pga or scale, not both")
    if "pga" in spec:
        from .motion import PGA_RULE, parse_pga

        if isinstance(spec["pga"], int) and not isinstance(spec["pga"], bool) and not _finite(spec["pga"]):
            raise _bad(f"{field}.pga", spec["pga"], PGA_RULE)  # parse_pga's float() would overflow
        parse_pga(spec["pga"], f"{field}.pga")
    if "scale" in spec:
        _number(spec, "scale", field, "must be a finite, non-zero number (a factor on the record)", lambda x: x != 0)
    if "delay" in spec:
        _number(spec, "delay", field, "must be a number >= 0 (s of model time before the record starts)", lambda x: x >= 0)


def _read_record(spec: Mapping[str, Any], field: str, base: Path):
    """The raw record of a checked spec (m/s², its first sample at t0); reader errors get the field."""
    from . import motion as gm

    if "fema_p695" in spec:
        key, rsn = "fema_p695", _rsn(spec["fema_p695"], field)
    else:
        key, path = "file", base / spec["file"]
    try:
        if key == "fema_p695":
            return gm.fema_p695(rsn, component=spec.get("component", "a"))
        return gm.read(path, unit=spec.get("unit"))
    except (InputError, OSError) as e:  # a MotionFileError already says <file>:<line>
        raise _bad(f"{field}.{key}", spec[key], str(e).replace("\n", "\\n") or type(e).__name__) from None


def _span(m) -> str:
    return f"the record runs {m.time[0]:g}–{m.time[-1]:g} s ({m.npts} samples at dt = {m.dt:g} s)"


def _window(m, spec: Mapping[str, Any], field: str):
    """The ``start`` / ``duration`` window of ``m`` on the record's clock, refused when it does not
    lie inside the record (its end may pass the last sample by at most one step)."""
    t = m.time
    tol = 1e-6 * m.dt
    start = float(spec.get("start", t[0]))
    if start < t[0] - tol:
        raise _bad(f"{field}.start", spec["start"], f"starts before the record; {_span(m)}")
    if start >= t[-1] - tol:
        raise _bad(f"{field}.start", spec["start"], f"starts at or beyond the record's end; {_span(m)}")
    end = start + float(spec.get("duration", t[-1] - start))
    if end > t[-1] + m.dt + tol:
        raise _bad(f"{field}.duration", spec["duration"], f"the window ends at {end:g} s, more than one step past the record's end; {_span(m)}")
    keep = (t >= start - tol) & (t <= end + tol)
    if keep.sum() < 2:
        key = "duration" if "duration" in spec else "start"
        raise _bad(f"{field}.{key}", spec[key], f"the window holds fewer than 2 samples; {_span(m)}")
    return m._with(m.acceleration[keep], f"window {start:g}–{end:g} s", t0=0.0), start


def motion_from_spec(spec: Mapping[str, Any], field: str, base: Path):
    """Read and process the ground motion a case describes; returns an :class:`exdem.motion.Motion`
    whose first sample is at t = 0 (the record's own start time is dropped).

    Source: ``fema_p695 = RSN`` (an integer, or ``"RSN953"``; ``component = "a"`` or ``"b"``) or
    ``file = "path"`` (K-NET, .AT2, or .csv with ``unit``), relative to the case file. Processing,
    in this order: ``baseline`` (``"polynomial"`` default, ``"linear"``, ``"mean"`` or ``"none"``),
    ``bandpass = [f_low, f_high]`` (Hz, either may be 0 for none), a window ``start`` /
    ``duration`` (s, on the record's clock), then ``pga`` (target peak: m/s², or a string with a
    unit, ``"0.3g"``) or ``scale`` (a factor). ``delay`` (s, default 0) is applied when the motion
    becomes a table. Every malformed key raises a one-line :class:`InputError` naming it.
    """
    return _process(spec, field, base)[0]


def _process(spec: Mapping[str, Any], field: str, base: Path):
    """The processed motion, its record window's start (s, record clock) and the scale factor."""
    with _processing(spec, field):
        return _process_steps(spec, field, base)


@contextlib.contextmanager
def _processing(spec: Any, field: str):
    """Numerical trouble while a record is read and processed (an overflow, a division by zero, a
    filter scipy cannot design or apply) becomes a one-line error naming the motion, never a
    traceback or a numpy warning on stderr."""
    try:
        with warnings.catch_warnings(), np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
            warnings.filterwarnings("error", category=RuntimeWarning)
            warnings.filterwarnings("error", message="Badly conditioned filter")  # scipy.signal.BadCoefficients
            yield
    except InputError as e:
        if str(e).startswith(field):
            raise
        raise _bad(field, spec, str(e)) from None
    except (ArithmeticError, ValueError, Warning) as e:  # FloatingPointError, OverflowError, ZeroDivisionError
        raise _bad(field, spec, f"the record cannot be processed with these settings ({type(e).__name__}: {e})") from None


def _process_steps(spec: Mapping[str, Any], field: str, base: Path):
    from .motion import parse_pga

    _check_spec(spec, field)
    m = _read_record(spec, field, base)
    if spec.get("baseline", "polynomial") != "none":
        m = m.baseline_corrected(spec.get("baseline", "polynomial"))
    if "bandpass" in spec:
        nyquist = 0.5 / m.dt
        low, high = (float(f) for f in spec["bandpass"])
        if max(low, high) >= nyquist:
            raise _bad(f"{field}.bandpass", spec["bandpass"], f"corners must lie below the record's Nyquist frequency {nyquist:g} Hz (dt = {m.dt:g} s)")
        try:
            m = m.bandpassed(low or None, high or None)
        except ValueError as e:  # scipy: a record shorter than the filter's padding
            raise _bad(f"{field}.bandpass", spec["bandpass"], f"cannot filter a record of {m.npts} samples at dt = {m.dt:g} s ({e})") from None
    start = float(m.t0)
    if "start" in spec or "duration" in spec:
        m, start = _window(m, spec, field)
    else:
        m = replace(m, t0=0.0)  # delay is the model time of the record's first sample
    factor = 1.0
    if "pga" in spec:
        if m.pga == 0.0:
            raise _bad(f"{field}.pga", spec["pga"], "the record is all zeros after processing; it has no peak to scale")
        factor = parse_pga(spec["pga"], f"{field}.pga") / m.pga
        if not math.isfinite(factor):
            raise _bad(f"{field}.pga", spec["pga"], f"the record's peak after processing, {m.pga:g} m/s², is too small to scale")
    elif "scale" in spec:
        factor = float(spec["scale"])
        if not math.isfinite(factor * m.pga):
            raise _bad(f"{field}.scale", spec["scale"], f"takes the record's peak {m.pga:g} m/s² beyond the range of a float")
    if factor != 1.0:
        m = m.scaled(factor)
    return m, start, factor


def _table(time: np.ndarray, value: np.ndarray, delay: float = 0.0) -> dict:
    # Start from rest: a zero sample just before the record, so the table holds 0 until the delay.
    if delay > 0:
        time = np.concatenate([[delay - min(1e-9, 0.5 * delay)], time + delay])
        value = np.concatenate([[0.0], value])
    return {"time": time.tolist(), "value": value.tolist()}


def history_name(field: str) -> str:
    """The file a motion's history goes to: ``absorbing[0].input_x_motion`` →
    ``motion_absorbing0_input_x.csv``, ``bc[2].motion`` → ``motion_bc2.csv``."""
    stem = re.sub(r"[._]motion$", "", field).replace("[", "").replace("]", "")
    return f"motion_{re.sub(r'[^A-Za-z0-9]+', '_', stem).strip('_')}.csv"


def _describe(spec: Mapping[str, Any], field: str, applied_as: str, m, start: float, factor: float, base: Path) -> dict:
    """What summary.json records of one motion: its source, processing and the applied peak."""
    from .motion import G

    info: dict[str, Any] = {"field": field}
    if "fema_p695" in spec:
        rsn, comp = _rsn(spec["fema_p695"], field), spec.get("component", "a")
        meta = m.metadata
        info.update(source=f"FEMA P695 RSN {rsn} component {comp}", rsn=rsn, component=comp,
                    record=f"{meta.get('event', '')} {meta.get('year', '')}, {meta.get('station', '')}, {meta.get('component_name', '')}")
    else:
        path = str((base / spec["file"]).resolve())
        info.update(source=path, file=path, record=Path(path).name, component=m.component)
    delay = float(spec.get("delay", 0.0))
    # window: the part of the record applied, [first, last] sample time on the record's own clock.
    info.update(applied_as=applied_as, scale=factor, pga=m.pga, pga_g=m.pga / G, start=start, duration=m.duration,
                window=[start, start + m.duration], delay=delay, dt=m.dt, samples=m.npts, history=history_name(field))
    return info


def _history(m, delay: float) -> tuple[np.ndarray, np.ndarray]:
    """Model time and acceleration (m/s²) of a motion as the engine sees it, from t = 0."""
    t = _table(m.time, m.acceleration, delay)
    time, accel = np.array(t["time"]), np.array(t["value"])
    if delay > 0:  # at rest from the model's start
        time, accel = np.concatenate([[0.0], time]), np.concatenate([[0.0], accel])
    return time, accel


def resolve_motions(case: Mapping[str, Any], base: Path, histories: dict | None = None) -> dict:
    """A copy of ``case`` with every ground-motion source replaced by its time table, and the list
    of what was applied under the top-level key ``motions`` (the engine copies it into
    summary.json). ``histories``, if given, receives ``file name → (time, acceleration)`` of each
    motion in model time (see :func:`exdem.api.run`)."""
    out = json.loads(json.dumps(_plain(case)))
    if "motions" in out:
        raise _bad("motions", out["motions"], "written by exdem from the motion specs of the case; remove it")
    described = []

    def resolve(spec, field, applied_as):
        m, start, factor = _process(spec, field, base)
        delay = float(spec.get("delay", 0.0))
        with _processing(spec, field):
            described.append(_describe(spec, field, applied_as, m, start, factor, base))
            if histories is not None:
                histories[history_name(field)] = _history(m, delay)
        return m, delay

    bcs = out.get("bc", [])
    for k, bc in enumerate(bcs if isinstance(bcs, list) else []):
        if isinstance(bc, dict) and "motion" in bc:
            kind = bc.get("kind")
            if kind not in ("acceleration", "velocity"):
                raise _bad(f"bc[{k}].kind", kind, "a motion drives an acceleration or velocity condition")
            if "table" in bc or "value" in bc:
                key = "table" if "table" in bc else "value"
                raise _bad(f"bc[{k}].{key}", bc[key], "give either a motion or a table/value, not both")
            spec, field = bc.pop("motion"), f"bc[{k}].motion"
            m, delay = resolve(spec, field, kind)
            with _processing(spec, field):
                bc["table"] = _table(m.time, m.acceleration if kind == "acceleration" else m.velocity(), delay)
    edges = out.get("absorbing", [])
    for k, a in enumerate(edges if isinstance(edges, list) else []):
        for axis in ("x", "z"):
            key = f"input_{axis}_motion"
            if isinstance(a, dict) and key in a:
                if f"input_{axis}" in a:
                    raise _bad(f"absorbing[{k}].input_{axis}", a[f"input_{axis}"], f"give either input_{axis} or {key}, not both")
                kind = a.get("input_kind", "outcrop")
                spec, field = a.pop(key), f"absorbing[{k}].{key}"
                m, delay = resolve(spec, field, f"{kind if isinstance(kind, str) else 'outcrop'} velocity")
                with _processing(spec, field):
                    a[f"input_{axis}"] = _table(m.time, m.velocity(), delay)
    if described:
        out["motions"] = described
    return out


def _has_motion(case: Mapping[str, Any]) -> bool:
    def tables(key):  # malformed sections are left to the engine, which names them
        items = case.get(key, [])
        return [t for t in items if isinstance(t, Mapping)] if isinstance(items, list) else []

    return any("motion" in bc for bc in tables("bc")) or any(
        k in a for a in tables("absorbing") for k in ("input_x_motion", "input_z_motion")
    )


def prepare_case(case: str | Path | Mapping[str, Any]) -> tuple[str, str, dict]:
    """``(text, format, histories)`` for a case given as a TOML path, TOML text or a dict;
    ``histories`` maps ``motion_<field>.csv`` → (model time, acceleration in m/s²) of each ground
    motion the case names (empty without motions).

    What the engine cannot judge, or judges with a poor message, is refused here with a one-line
    :class:`InputError`: a case file that is not a regular file, is larger than
    :data:`MAX_CASE_BYTES` or is not UTF-8; a TOML date or time as a value; a sensor name that is
    not a safe file name (see :func:`check_document`); in a case handed on as JSON (a dict, or a
    case with ground motions), a value JSON cannot hold."""
    base = Path.cwd()
    histories: dict = {}
    if isinstance(case, Mapping):
        try:
            doc = _plain(case)
        except RecursionError:
            raise InputError("case: tables or arrays nested too deeply") from None
        as_json = True
    elif isinstance(case, (str, os.PathLike)):
        path = Path(case)
        if isinstance(case, os.PathLike) or (len(str(case)) < 4096 and "\n" not in str(case)):
            text, base = read_case_file(path), path.resolve().parent
        else:
            text = str(case)
        try:
            text.encode("utf-8")
        except UnicodeEncodeError as e:
            raise InputError(f"case = {text[e.start:e.end]!r}: a lone surrogate is not text; give the case as valid Unicode") from None
        try:
            doc = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, RecursionError):
            return text, "toml", histories  # the engine reports the syntax error (or the nesting) with its line
        as_json = _has_motion(doc)
    else:
        raise _bad("case", case, "must be the path of a TOML case file, TOML text or a dict")
    check_document(doc, as_json=as_json)
    if not as_json:
        return text, "toml", histories  # the engine parses it, with line numbers in its messages
    if _has_motion(doc):
        doc = resolve_motions(doc, base, histories)
    try:
        return json.dumps(_plain(doc), allow_nan=False), "json", histories
    except (TypeError, ValueError, RecursionError) as e:  # check_document refuses these first
        raise InputError(f"case: cannot be handed to the engine as JSON ({e})") from None


def read_case_file(path: Path) -> str:
    """The text of a case file. Refused with a one-line error: a missing path
    (:class:`FileNotFoundError`), a directory, device, pipe or socket (which could block or never
    end), a file over :data:`MAX_CASE_BYTES`, bytes that are not UTF-8 (naming the line)."""
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError, ValueError):  # ValueError: a NUL byte in the name
        raise FileNotFoundError(f"case file {_one_line(str(path))!r} not found") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "a device, pipe or socket"
        raise InputError(f"case file {_one_line(str(path))!r}: is {kind}, not a case file")
    if st.st_size > MAX_CASE_BYTES:
        raise InputError(f"case file {_one_line(str(path))!r}: {st.st_size / 2**20:.0f} MiB, larger than the {MAX_CASE_BYTES // 2**20} MiB a case file may have")
    with open(path, "rb") as fh:
        data = fh.read(MAX_CASE_BYTES + 1)
    if len(data) > MAX_CASE_BYTES:
        raise InputError(f"case file {_one_line(str(path))!r}: larger than the {MAX_CASE_BYTES // 2**20} MiB a case file may have")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        column = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise InputError(f"case (line {line}, column {column}) = {data[e.start : e.end]!r}: not UTF-8; a case file must be UTF-8 text") from None


def _one_line(text: str) -> str:
    """``text`` with every control character and line separator escaped (``\\n``, ``\\x00``, …)."""
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], text)


def _field_name(path: tuple) -> str:
    out = ""
    for k in path:
        if isinstance(k, int):
            out += f"[{k}]"
        else:
            name = k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False)
            out += f".{name}" if out else name
    return out or "case"


def _leaves(doc: Any):
    """``(path, value)`` of every value that is not a table or an array, in document order (a
    loop, not a recursion: arrays may be nested hundreds deep)."""
    stack = [((), doc)]
    while stack:
        path, node = stack.pop()
        if isinstance(node, Mapping):
            stack.extend((path + (k,), v) for k, v in reversed(list(node.items())))
        elif isinstance(node, (list, tuple)):
            stack.extend((path + (i,), v) for i, v in reversed(list(enumerate(node))))
        else:
            yield path, node


def check_document(doc: Mapping[str, Any], as_json: bool = False) -> None:
    """What a parsed case may not hold whatever the engine says of it: a TOML date or time (no
    field takes one), a sensor name that is not a safe file name (``sensor_<name>.csv``: no ``/``,
    ``\\``, NUL or other control character, at most :data:`MAX_SENSOR_NAME_BYTES` bytes). With
    ``as_json`` (the case goes to the engine as JSON), also NaN, infinities and values JSON has no
    form for. Each gives a one-line :class:`InputError` naming the field."""
    for path, value in _leaves(doc):
        if isinstance(value, (datetime.date, datetime.time)):  # a datetime is a date
            raise InputError(_one_line(f"{_field_name(path)} = {value.isoformat()}: a TOML date or time; no case field takes one"))
        if as_json:
            if isinstance(value, float) and not math.isfinite(value):
                raise _bad(_field_name(path), value, "must be a finite number")
            if value is not None and not isinstance(value, (str, int, float)):
                raise _bad(_field_name(path), value, "not a case value: give a number, a string, a bool, an array or a table")
    sensors = doc.get("sensor")
    for k, sensor in enumerate(sensors if isinstance(sensors, list) else []):
        name = sensor.get("name") if isinstance(sensor, Mapping) else None
        if not isinstance(name, str):
            continue  # the engine names a malformed sensor
        why = "it names the file sensor_<name>.csv of its history"
        if "/" in name or "\\" in name or _CONTROL.search(name):
            raise _bad(f"sensor[{k}].name", name, f"must not contain /, \\, NUL or another control character: {why}")
        if len(name.encode("utf-8", "surrogatepass")) > MAX_SENSOR_NAME_BYTES:
            raise _bad(f"sensor[{k}].name", name, f"longer than {MAX_SENSOR_NAME_BYTES} bytes: {why}")


def load_case(case: str | Path | Mapping[str, Any]) -> tuple[str, str]:
    """Return ``(text, format)`` for a case given as a TOML path, TOML text or a dict."""
    text, fmt, _ = prepare_case(case)
    return text, fmt
