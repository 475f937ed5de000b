"""Case documents: TOML files or Python dicts with the same keys (see docs/case-format.md).

Ground motions named in a case (``motion = {...}`` in a ``[[bc]]``, ``input_x_motion`` /
``input_z_motion`` in an ``[[absorbing]]``) are read and processed here, with
:mod:`exdem.motion`, and handed to the engine as time tables.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ._core import InputError

MOTION_KEYS = {"fema_p695", "component", "file", "unit", "pga", "scale", "baseline", "bandpass", "start", "duration", "delay"}


def _plain(value: Any) -> Any:
    """numpy arrays and scalars → lists and floats, so a dict case serialises to JSON."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def motion_from_spec(spec: Mapping[str, Any], field: str, base: Path):
    """Read and process the ground motion a case describes; returns an :class:`exdem.motion.Motion`.

    Source: ``fema_p695 = RSN`` (with ``component = "a"`` or ``"b"``) or ``file = "path"`` (K-NET,
    .AT2, or .csv with ``unit``), relative to the case file. Processing, in this order:
    ``baseline`` (``"polynomial"`` default, ``"linear"``, ``"mean"`` or ``"none"``), ``bandpass =
    [f_low, f_high]`` (Hz, either may be 0 for none), a window ``start`` / ``duration`` (s), then
    ``pga`` (target peak, m/s²) or ``scale`` (a factor). ``delay`` (s, default 0) is applied when
    the motion becomes a table: the record starts at that model time (e.g. after a gravity stage),
    and the table holds its first value (zero) before.
    """
    from . import motion as gm

    unknown = set(spec) - MOTION_KEYS
    if unknown:
        raise InputError(f"{field}.{sorted(unknown)[0]} = {sorted(unknown)[0]}: unknown key; accepted keys: {', '.join(sorted(MOTION_KEYS))}")
    if ("fema_p695" in spec) == ("file" in spec):
        raise InputError(f"{field} = {dict(spec)}: give exactly one source, fema_p695 = RSN or file = \"path\"")
    if "fema_p695" in spec:
        m = gm.fema_p695(int(spec["fema_p695"]), component=str(spec.get("component", "a")))
    else:
        m = gm.read(base / str(spec["file"]), unit=spec.get("unit"))
    method = spec.get("baseline", "polynomial")
    if method != "none":
        m = m.baseline_corrected(method)
    if "bandpass" in spec:
        low, high = spec["bandpass"]
        m = m.bandpassed(low or None, high or None)
    if "start" in spec or "duration" in spec:
        t = m.time
        start = float(spec.get("start", t[0]))
        end = start + float(spec.get("duration", t[-1] - start))
        keep = (t >= start - 1e-12) & (t <= end + 1e-12)
        if keep.sum() < 2:
            raise InputError(f"{field}.start = {start}: the window holds fewer than 2 samples of the record")
        from dataclasses import replace

        m = replace(m, acceleration=m.acceleration[keep], t0=0.0)
    if "pga" in spec and "scale" in spec:
        raise InputError(f"{field}.pga = {spec['pga']}: give either pga or scale")
    if "pga" in spec:
        m = m.scaled_to_pga(float(spec["pga"]), unit="m/s2")
    elif "scale" in spec:
        m = m.scaled(float(spec["scale"]))
    return m


def _table(time: np.ndarray, value: np.ndarray, delay: float = 0.0) -> dict:
    if not (np.isfinite(delay) and delay >= 0):
        raise InputError(f"motion.delay = {delay}: must be >= 0 (s)")
    # Start from rest: a zero sample just before the record, so the table holds 0 until the delay.
    time = np.concatenate([[time[0] + delay - 1e-9], time + delay]) if delay > 0 else time
    value = np.concatenate([[0.0], value]) if delay > 0 else value
    return {"time": time.tolist(), "value": value.tolist()}


def resolve_motions(case: Mapping[str, Any], base: Path) -> dict:
    """A copy of ``case`` with every ground-motion source replaced by its time table."""
    out = json.loads(json.dumps(_plain(case)))
    for k, bc in enumerate(out.get("bc", [])):
        if "motion" in bc:
            field = f"bc[{k}].motion"
            spec = bc.pop("motion")
            m = motion_from_spec(spec, field, base)
            kind, delay = bc.get("kind"), float(spec.get("delay", 0.0))
            if kind == "acceleration":
                bc["table"] = _table(m.time, m.acceleration, delay)
            elif kind == "velocity":
                bc["table"] = _table(m.time, m.velocity(), delay)
            else:
                raise InputError(f"bc[{k}].kind = {kind}: a motion drives an acceleration or velocity condition")
    for k, a in enumerate(out.get("absorbing", [])):
        for axis in ("x", "z"):
            key = f"input_{axis}_motion"
            if key in a:
                spec = a.pop(key)
                m = motion_from_spec(spec, f"absorbing[{k}].{key}", base)
                a[f"input_{axis}"] = _table(m.time, m.velocity(), float(spec.get("delay", 0.0)))
    return out


def _has_motion(case: Mapping[str, Any]) -> bool:
    return any("motion" in bc for bc in case.get("bc", [])) or any(
        k in a for a in case.get("absorbing", []) for k in ("input_x_motion", "input_z_motion")
    )


def load_case(case: str | Path | Mapping[str, Any]) -> tuple[str, str]:
    """Return ``(text, format)`` for a case given as a TOML path, TOML text or a dict."""
    base = Path.cwd()
    if isinstance(case, Mapping):
        doc = case
    else:
        path = Path(case)
        if isinstance(case, Path) or (len(str(case)) < 4096 and "\n" not in str(case)):
            if not path.is_file():
                raise FileNotFoundError(f"case file {str(path)!r} not found")
            text, base = path.read_text(encoding="utf-8"), path.resolve().parent
        else:
            text = str(case)
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError:
            return text, "toml"  # the engine reports the syntax error with its line
        if not _has_motion(doc):
            return text, "toml"  # the engine parses it, with line numbers in its messages
    if _has_motion(doc):
        doc = resolve_motions(doc, base)
    return json.dumps(_plain(doc)), "json"
