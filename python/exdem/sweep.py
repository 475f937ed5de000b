"""Sweeps of many runs (``exdem sweep SWEEP.toml --out DIR``) on a Dask cluster.

A sweep file names a base case and the axes to vary (docs/sweeps.md)::

    case = "case.toml"                      # relative to the sweep file
    [motion]
    fields = ["bc[1].motion"]               # the case's motion specs the record axis replaces
    tail = 2.0                              # the last stage ends 2 s after the record
    [axes]
    record = [1111, { fema_p695 = 953, component = "b" }, { file = "records/x.AT2" }]
    scale = [0.5, 1.0, 2.0]                 # or pga = ["0.1g", ...] or sa = [...] with [intensity]
    "material[0].E" = [2e8, 3e8]            # any case field by dotted path
    seed = [1, 2]                           # the seed of every random packing
    [edp]
    surface = "top"
    drift = ["top", "base"]

Runs are the product of the axes (or an explicit ``[[run]]`` list). Each run is resolved into a
case dict (its motion specs with an explicit ``scale`` or ``pga``) whose key is a short SHA-256 of
its canonical JSON (record files by their content hash). A run writes ``DIR/runs/<key>/`` through a
temporary folder renamed when it is complete, ending with ``run.json`` (the run's row: axis values,
engineering demand parameters, status): a folder with ``run.json`` is a finished run and is
skipped when the sweep is run again. ``DIR/results.csv`` and ``DIR/results.parquet`` are rebuilt
from the run folders, one row per run of the sweep.

Runs execute in Dask worker processes (a ``LocalCluster`` on 127.0.0.1 by default, one thread
per worker, ``RAYON_NUM_THREADS`` set to the engine threads per worker); a run's own failure is
data (its row says ``failed`` and why), a worker that dies is replaced and its run retried on
another worker (Dask's ``allowed-failures``).
"""

from __future__ import annotations

import contextlib
import copy
import difflib
import fcntl
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import sys
import time
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._core import InputError

TOP_KEYS = ("case", "name", "motion", "axes", "run", "intensity", "edp", "shared_gravity")
MOTION_TABLE_KEYS = ("fields", "tail")
INTENSITY_KEYS = ("period", "damping", "normalise", "mce")
EDP_KEYS = ("surface", "drift", "drift_height", "collapse_drift")
INTENSITY_AXES = ("scale", "pga", "sa")
RECORD_KEYS = ("fema_p695", "component", "file", "unit", "start", "duration", "baseline", "bandpass", "label")
SOURCE_KEYS = ("fema_p695", "component", "file", "unit")
DEFAULT_COLLAPSE_DRIFT = 0.10
RESIDUAL_SHARE = 0.10  # residual drift: the mean over the last 10 % of the rows after the start
KEY_CHARS = 12
G = 9.80665


# ---------------------------------------------------------------------------------------------
# The sweep file
# ---------------------------------------------------------------------------------------------


def _err(where: str, value: Any, rule: str) -> InputError:
    from .motion import show

    return InputError(f"{where} = {show(value)}: {rule}")


def _unknown(where: str, key: str, value: Any, known: tuple) -> InputError:
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    hint = f"did you mean `{close[0]}`?" if close else f"known: {', '.join(known)}"
    return _err(f"{where}.{key}" if where else key, value, f"unknown key; {hint}")


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(float(x))


@dataclass
class Sweep:
    """A parsed sweep file: the base case, the runs' axis values and how results are measured."""

    path: Path
    name: str
    case_path: Path
    base: dict
    motion_fields: list[str]
    tail: float | None
    runs: list[dict]  # axis name -> value, one dict per run, in order
    axis_names: list[str]
    intensity: dict = field(default_factory=dict)
    edp: dict = field(default_factory=dict)
    shared_gravity: bool = True  # runs of one model start from one saved gravity state


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; every problem is a one-line :class:`InputError` naming the key
    or axis (``axes.scale = [0, 1]: ...``)."""
    from .case import read_case_file

    path = Path(path)
    try:
        doc = tomllib.loads(read_case_file(path))
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"sweep file {path}: not valid TOML ({e})") from None
    where = path.name
    for key in doc:
        if key not in TOP_KEYS:
            raise _unknown("", key, doc[key], TOP_KEYS)
    if not isinstance(doc.get("case"), str):
        raise _err("case", doc.get("case", "(missing)"), "must be the path of the base case file, relative to the sweep file")
    case_path = (path.resolve().parent / doc["case"]).resolve()
    try:
        base = tomllib.loads(read_case_file(case_path))
    except tomllib.TOMLDecodeError as e:
        raise _err("case", doc["case"], f"the base case is not valid TOML ({e}); exdem check names the line") from None
    name = doc.get("name", path.stem)
    if not isinstance(name, str):
        raise _err("name", name, "must be a string")

    motion = _table(doc, "motion", MOTION_TABLE_KEYS)
    present = _motion_fields(base)
    fields = motion.get("fields", present)
    if not (isinstance(fields, list) and fields and all(isinstance(f, str) for f in fields)):
        raise _err("motion.fields", fields, "must be a list of the base case's motion fields, e.g. [\"bc[1].motion\"]")
    for f in fields:
        if f not in present:
            raise _err("motion.fields", f, f"not a motion spec of the base case; it has: {', '.join(present) or 'none'}")
    tail = motion.get("tail")
    if tail is not None and not (_is_number(tail) and tail >= 0):
        raise _err("motion.tail", tail, "must be a number of seconds >= 0 (the last stage ends that long after the record)")

    intensity = _table(doc, "intensity", INTENSITY_KEYS)
    edp = _table(doc, "edp", EDP_KEYS)
    if ("axes" in doc) == ("run" in doc):
        raise _err("axes", doc.get("axes", "(missing)"), "give either an [axes] table (runs = their product) or a [[run]] list, not both")
    base_dir = path.resolve().parent
    if "axes" in doc:
        axes = doc["axes"]
        if not isinstance(axes, dict) or not axes:
            raise _err("axes", axes, "must be a table of axis = [values], at least one axis")
        values = {}
        for axis, v in axes.items():
            _check_axis(axis, v, f"axes.{axis}", base)
            if axis == "record" and isinstance(v, str):
                v = _record_set(v, f"axes.{axis}")
            if not isinstance(v, list) or not v:
                raise _err(f"axes.{axis}", v, "an axis is a non-empty list of values")
            values[axis] = [_check_value(axis, x, f"axes.{axis}[{k}]", base, base_dir, fields) for k, x in enumerate(v)]
        names = list(values)
        runs = [dict(zip(names, combo)) for combo in itertools.product(*values.values())]
    else:
        table = doc["run"]
        if not isinstance(table, list) or not table or not all(isinstance(r, dict) for r in table):
            raise _err("run", table, "must be a list of [[run]] tables")
        runs, names = [], []
        for k, r in enumerate(table):
            if not r:
                raise _err(f"run[{k}]", r, "an empty run; give at least one axis value")
            for a, x in r.items():
                _check_axis(a, x, f"run[{k}].{a}", base)
            runs.append({a: _check_value(a, x, f"run[{k}].{a}", base, base_dir, fields) for a, x in r.items()})
            names += [a for a in r if a not in names]
    given = [a for a in INTENSITY_AXES if a in names]
    if len(given) > 1:
        table = "axes" if "axes" in doc else "run"
        raise InputError(f"{table}.{given[1]}: give one intensity axis (scale, pga or sa) in a sweep; this one also has {given[0]}")
    _check_intensity(intensity, given[0] if given else None)
    _check_edp(edp, base)
    if "record" in names and not fields:
        raise _err("axes.record", "record", "the base case has no motion spec for the records to replace")
    shared = doc.get("shared_gravity", True)
    if not isinstance(shared, bool):
        raise _err("shared_gravity", shared, "must be true (runs of one model start from one saved gravity state) or false")
    return Sweep(path.resolve(), name, case_path, base, fields, tail, runs, names, intensity, edp, shared)


def _table(doc: dict, key: str, known: tuple) -> dict:
    t = doc.get(key, {})
    if not isinstance(t, dict):
        raise _err(key, t, "must be a table")
    for k in t:
        if k not in known:
            raise _unknown(key, k, t[k], known)
    return t


def _motion_fields(case: dict) -> list[str]:
    out = []
    for k, bc in enumerate(case.get("bc", []) if isinstance(case.get("bc"), list) else []):
        if isinstance(bc, dict) and "motion" in bc:
            out.append(f"bc[{k}].motion")
    for k, a in enumerate(case.get("absorbing", []) if isinstance(case.get("absorbing"), list) else []):
        for axis in ("x", "z"):
            if isinstance(a, dict) and f"input_{axis}_motion" in a:
                out.append(f"absorbing[{k}].input_{axis}_motion")
    return out


def _record_set(text: str, where: str) -> list:
    """``"fema_p695:farfield"`` (or another set of exdem.motion.FEMA_SETS): both components of
    every record of the set."""
    from .motion import FEMA_SETS, fema_p695_records

    m = re.fullmatch(r"fema_p695:(\w+)", text)
    if not m or m.group(1) not in FEMA_SETS:
        raise _err(where, text, f"a record axis is a list of records, or one of {', '.join('fema_p695:' + s for s in FEMA_SETS)}")
    return [{"fema_p695": r["rsn"], "component": c} for r in fema_p695_records() if r["record_set"] == m.group(1) for c in sorted(r["components"])]


def _check_value(axis: str, value: Any, where: str, base: dict, base_dir: Path, fields: list[str]) -> Any:
    """One axis value, checked and normalised (records as spec tables, files made absolute)."""
    from .motion import parse_pga

    if axis == "record":
        return _record(value, where, base_dir)
    if axis == "scale":
        if not (_is_number(value) and value > 0):
            raise _err(where, value, "a scale factor must be a positive number")
        return float(value)
    if axis in ("pga", "sa"):
        parse_pga(value, where)  # a number (m/s²) or a string with its unit
        return value
    if axis == "seed":
        if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
            raise _err(where, value, "a seed must be an integer >= 0")
        if not any(isinstance(r, dict) and r.get("packing") == "random" for r in base.get("region", [])):
            raise _err(where, value, "the base case has no random packing (region with packing = \"random\") whose seed it could set")
        return value
    return value


AXIS_NAMES = ("record", "scale", "pga", "sa", "seed", "a dotted case path such as material[0].E")


def _check_axis(axis: str, values: Any, where: str, base: dict) -> None:
    """An axis name: one of AXIS_NAMES or a path that exists in the base case (its last key may
    be new)."""
    if axis in AXIS_NAMES[:-1]:
        return
    if "." not in axis and "[" not in axis:
        close = difflib.get_close_matches(axis, AXIS_NAMES[:-1], n=1, cutoff=0.6)
        hint = f"did you mean `{close[0]}`?" if close else f"an axis is one of {', '.join(AXIS_NAMES)}"
        raise _err(where, values, f"unknown key; {hint}")
    _resolve_path(base, axis, where, values)


def _record(value: Any, where: str, base_dir: Path) -> dict:
    if isinstance(value, int) and not isinstance(value, bool):
        value = {"fema_p695": value}
    if isinstance(value, str) and re.fullmatch(r"\d+[ab]?", value):
        value = {"fema_p695": int(value.rstrip("ab")), "component": value[-1] if value[-1] in "ab" else "a"}
    if not isinstance(value, dict):
        raise _err(where, value, 'a record is a FEMA P695 RSN (1111, "1111b") or a table { fema_p695 = 953, component = "b" } / { file = "x.AT2" }')
    for k in value:
        if k not in RECORD_KEYS:
            raise _unknown(where, k, value[k], RECORD_KEYS)
    spec = dict(value)
    if ("fema_p695" in spec) == ("file" in spec):
        raise _err(where, value, "give exactly one source, fema_p695 = RSN or file = \"path\"")
    if "file" in spec:
        if not isinstance(spec["file"], str):
            raise _err(f"{where}.file", spec["file"], "must be the path of a record file, relative to the sweep file")
        spec["file"] = str((base_dir / spec["file"]).resolve())
    if "fema_p695" in spec:
        from .case import _rsn

        spec["fema_p695"] = _rsn(spec["fema_p695"], where)
        spec.setdefault("component", "a")
    return spec


def record_label(spec: dict) -> str:
    if "label" in spec:
        return str(spec["label"])
    if "fema_p695" in spec:
        return f"RSN{spec['fema_p695']}{spec.get('component', 'a')}"
    return Path(spec["file"]).name


def _check_intensity(intensity: dict, axis: str | None) -> None:
    if "damping" in intensity and not (_is_number(intensity["damping"]) and 0 <= intensity["damping"] < 1):
        raise _err("intensity.damping", intensity["damping"], "must be a damping ratio in [0, 1)")
    if "period" in intensity and not (_is_number(intensity["period"]) and intensity["period"] > 0):
        raise _err("intensity.period", intensity["period"], "must be the period T1 in s, > 0")
    if axis == "sa" and "period" not in intensity:
        raise InputError("intensity.period = (missing): the sa axis (Sa(T1)) needs the period T1 in s")
    if "normalise" in intensity:
        if intensity["normalise"] != "fema_p695":
            raise _err("intensity.normalise", intensity["normalise"], 'must be "fema_p695" (PGV normalisation, set median Sa(T) to the target)')
        if axis != "sa":
            raise InputError('intensity.normalise = "fema_p695": scales the set\'s median Sa(T) to each target: needs an sa axis')
    if "mce" in intensity:
        from .motion import parse_pga

        parse_pga(intensity["mce"], "intensity.mce")


def _check_edp(edp: dict, base: dict) -> None:
    sensors = {s.get("name"): s for s in base.get("sensor", []) if isinstance(s, dict)}
    if "surface" in edp and edp["surface"] not in sensors:
        raise _err("edp.surface", edp["surface"], f"not a sensor of the base case; it has: {', '.join(map(str, sensors)) or 'none'}")
    if "drift" in edp:
        d = edp["drift"]
        if not (isinstance(d, list) and len(d) == 2 and all(x in sensors for x in d) and d[0] != d[1]):
            raise _err("edp.drift", d, f"must be [top, bottom]: two sensors of the base case ({', '.join(map(str, sensors)) or 'none'})")
    if "drift_height" in edp and not (_is_number(edp["drift_height"]) and edp["drift_height"] > 0):
        raise _err("edp.drift_height", edp["drift_height"], "must be the storey height in m, > 0")
    if "collapse_drift" in edp and not (_is_number(edp["collapse_drift"]) and edp["collapse_drift"] > 0):
        raise _err("edp.collapse_drift", edp["collapse_drift"], "must be a drift ratio > 0 (0.1 = 10 %)")


# ---------------------------------------------------------------------------------------------
# Dotted paths into a case
# ---------------------------------------------------------------------------------------------


def _path_parts(path: str, where: str) -> list:
    parts = []
    for token in re.finditer(r"([^.\[\]]+)|\[(\d+)\]|(\.)", path):
        if token.group(1) is not None:
            parts.append(token.group(1))
        elif token.group(2) is not None:
            parts.append(int(token.group(2)))
    if not parts or re.sub(r"[^.\[\]]+|\[\d+\]|\.", "", path):
        raise _err(where, path, "a case path is keys joined by dots, with [i] for list entries, e.g. material[0].E")
    return parts


def _resolve_path(case: dict, path: str, where: str, value: Any = None) -> tuple[Any, Any]:
    """``(container, key)`` of a dotted path: ``material[0].E``, ``material.pier.E`` (a list of
    tables entered by an entry's ``name``), ``stage[1].duration``."""
    parts = _path_parts(path, where)
    node: Any = case
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        seen = ".".join(map(str, parts[:k])) or "the case"
        if isinstance(node, list):
            if isinstance(part, str):  # a named entry
                hits = [i for i, v in enumerate(node) if isinstance(v, dict) and v.get("name") == part]
                if not hits:
                    names = [str(v.get("name")) for v in node if isinstance(v, dict)]
                    raise _err(where, value, f"{seen} has no entry named {part!r} (names: {', '.join(names)})")
                part = hits[0]
            if not 0 <= part < len(node):
                raise _err(where, value, f"{seen} has {len(node)} entries; index {part} is outside")
        elif isinstance(node, dict):
            if isinstance(part, int):
                raise _err(where, value, f"{seen} is a table, not a list; use its key")
            if part not in node and not last:
                raise _err(where, value, f"{seen} has no key {part!r}")
        else:
            raise _err(where, value, f"{seen} is a value, not a table or list")
        if last:
            return node, part
        node = node[part]
    raise AssertionError


def set_path(case: dict, path: str, value: Any, where: str = "axis") -> None:
    container, key = _resolve_path(case, path, where, value)
    container[key] = value


def get_path(case: dict, path: str) -> Any:
    container, key = _resolve_path(case, path, path)
    return container[key]


# ---------------------------------------------------------------------------------------------
# Resolving runs
# ---------------------------------------------------------------------------------------------


def _canonical(doc: Any) -> str:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def _file_digest(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return "sha256:" + h.hexdigest()


def case_key(case: dict) -> str:
    """Short SHA-256 of the resolved case's canonical JSON; record files count by their content
    (so a sweep folder keeps its keys when the tree is moved)."""
    doc = copy.deepcopy(case)
    for f in _motion_fields(doc):
        spec = get_path(doc, f)
        if isinstance(spec, dict) and "file" in spec and os.path.isfile(spec["file"]):
            spec["file"] = _file_digest(spec["file"])
    return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:KEY_CHARS]


# What a run may change and still start from another run's gravity state (the engine checks the
# same, exdem.run(initial_state=...)): the title, stages after the first, frame output and its
# motion specs, when each starts after the first stage. Tables given as such stay in the key.
_MOTION_KEYS = {"bc": ("motion",), "absorbing": ("input_x_motion", "input_z_motion")}


def gravity_key(case: dict) -> str | None:
    """Short SHA-256 of what determines a run's gravity state (its first stage's end), or None
    when its motions may act within that stage (a delay shorter than the stage, or a first stage
    given in steps), so that it runs whole. Runs with one key start from one saved state."""
    stages = case.get("stage") or []
    first = stages[0] if stages and isinstance(stages[0], dict) else {}
    if not _is_number(first.get("duration")):
        return None
    doc = copy.deepcopy(case)
    for section, keys in _MOTION_KEYS.items():
        for item in doc.get(section) or []:
            for key in keys:
                spec = item.pop(key, None) if isinstance(item, dict) else None
                if isinstance(spec, dict) and float(spec.get("delay", 0.0)) < float(first["duration"]):
                    return None
    for key in ("title", "motions"):
        doc.pop(key, None)
    output = dict(doc.get("output") or {})
    for key in ("vtk", "frame_interval"):
        output.pop(key, None)
    if "history_interval" not in output:  # its default (2000 rows over the run) counts every stage
        output["stage_lengths"] = [[s.get("duration"), s.get("steps")] for s in stages if isinstance(s, dict)]
    doc["output"] = output
    doc["stage"] = stages[:1]
    return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:KEY_CHARS]


@dataclass
class Run:
    index: int
    key: str
    values: dict  # axis -> value as given (records as labels)
    case: dict
    record: str | None
    im_name: str
    im: float | None  # the run's intensity: scale, PGA (m/s²) or Sa(T1) (m/s²)


def _base_spec(sweep: Sweep, f: str) -> dict:
    spec = dict(get_path(sweep.base, f))
    if "file" in spec:
        spec["file"] = str((sweep.case_path.parent / spec["file"]).resolve())
    return spec


class _Records:
    """Each distinct record as the base spec processes it (window, baseline, band), unscaled: its
    PGA and Sa(T1), cached."""

    def __init__(self, sweep: Sweep):
        self.sweep = sweep
        self.cache: dict[str, dict] = {}

    def unscaled(self, spec: dict, where: str) -> dict:
        key = _canonical(spec)
        if key not in self.cache:
            from .case import _process
            from .spectra import response_spectrum

            plain = {k: v for k, v in spec.items() if k not in ("pga", "scale", "label")}
            m, _, _ = _process(plain, where, self.sweep.case_path.parent)
            info = {"pga": m.pga, "duration": m.duration}
            if "period" in self.sweep.intensity:
                damping = float(self.sweep.intensity.get("damping", 0.05))
                info["sa"] = float(response_spectrum(m.acceleration, m.dt, [float(self.sweep.intensity["period"])], damping).psa[0])
            if "pga" in spec:
                from .motion import parse_pga

                info["base_factor"] = parse_pga(spec["pga"]) / m.pga
            else:
                info["base_factor"] = float(spec.get("scale", 1.0))
            self.cache[key] = info
        return self.cache[key]


def resolve_runs(sweep: Sweep) -> list[Run]:
    """Every run of the sweep as a case dict with its key, axis values and intensity."""
    from .motion import parse_pga

    records = _Records(sweep)
    axis = next((a for a in ("sa", "pga", "scale") if a in sweep.axis_names), None)
    fema = sweep.intensity.get("normalise") == "fema_p695"
    # FEMA P695: each record normalised by its PGV factor NM_i (published with the set), then the
    # set scaled so that the median Sa(T) of the normalised records equals the target.
    set_median = None
    if fema:
        sas = []
        for r in {_canonical(v["record"]): v["record"] for v in sweep.runs if "record" in v}.values():
            spec = {**_base_spec(sweep, sweep.motion_fields[0]), **_source(r)}
            if "fema_p695" not in spec:
                raise _err("intensity.normalise", "fema_p695", f"record {record_label(r)} is not a FEMA P695 record")
            sas.append(_nm(spec["fema_p695"]) * records.unscaled(spec, "axes.record")["sa"])
        set_median = float(np.median(sas))
    runs = []
    for index, values in enumerate(sweep.runs):
        case = copy.deepcopy(sweep.base)
        for a, v in values.items():
            if a not in ("record", "scale", "pga", "sa", "seed"):
                set_path(case, a, v, f"axes.{a}")
        if "seed" in values:
            for r in case.get("region", []):
                if isinstance(r, dict) and r.get("packing") == "random":
                    r["seed"] = values["seed"]
        im = None
        end = 0.0
        for f in sweep.motion_fields:
            spec = _base_spec(sweep, f)
            if "record" in values:
                spec = {k: v for k, v in spec.items() if k not in SOURCE_KEYS}
                spec.update(_source(values["record"]))
                if "component" in spec and "fema_p695" not in spec:
                    spec.pop("component")
            where = f"{sweep.path.name}: {f}"
            info = records.unscaled(spec, where)
            if axis == "scale":
                factor, im = info["base_factor"] * values["scale"], values["scale"]
            elif axis == "pga":
                target = parse_pga(values["pga"])
                factor, im = target / info["pga"], target
            elif axis == "sa":
                target = parse_pga(values["sa"])
                if fema:
                    factor = _nm(spec["fema_p695"]) * target / set_median
                else:
                    factor = target / info["sa"]
                im = target
            else:
                factor = info["base_factor"]
                im = factor
            spec.pop("pga", None)
            spec.pop("label", None)
            spec["scale"] = factor
            set_path(case, f, spec)
            end = max(end, float(spec.get("delay", 0.0)) + info["duration"])
        if sweep.tail is not None and sweep.motion_fields:
            _set_end(case, end + sweep.tail, sweep.path.name)
        shown = {a: (record_label(v) if a == "record" else v) for a, v in values.items()}
        record = shown.get("record") or (record_label(_base_spec(sweep, sweep.motion_fields[0])) if sweep.motion_fields else None)
        runs.append(Run(index, case_key(case), shown, case, record, axis or "scale", im))
    seen: dict[str, Run] = {}
    for r in runs:
        if r.key in seen:
            raise InputError(f"{sweep.path.name}: runs {seen[r.key].index} ({_show_values(seen[r.key].values)}) and {r.index} ({_show_values(r.values)}) resolve to the same case (key {r.key}); remove the repeated axis value")
        seen[r.key] = r
    return runs


def _source(record: dict) -> dict:
    return {k: v for k, v in record.items() if k in RECORD_KEYS}


def _nm(rsn: int) -> float:
    from .motion import fema_p695_records

    return float(next(r["normalization_factor"] for r in fema_p695_records() if r["rsn"] == rsn))


def _set_end(case: dict, end: float, where: str) -> None:
    """The last stage's duration so that the run ends at model time ``end``."""
    stages = case.get("stage", [])
    before = 0.0
    for s in stages[:-1]:
        if "duration" not in s:
            raise InputError(f"{where}: motion.tail needs every stage but the last to give its duration (stage {s.get('name')} gives steps)")
        before += float(s["duration"])
    if end <= before:
        raise InputError(f"{where}: motion.tail: the record ends at {end:g} s, before the last stage starts ({before:g} s)")
    stages[-1].pop("steps", None)
    stages[-1]["duration"] = end - before


def _show_values(values: dict) -> str:
    return ", ".join(f"{a} = {v}" for a, v in values.items())


# ---------------------------------------------------------------------------------------------
# One run (on a worker)
# ---------------------------------------------------------------------------------------------


def gravity_state(case: dict, states_dir: str, key: str, threads: int = 1) -> dict:
    """The gravity state of ``case`` at ``states_dir/<key>.bin``: the file there if it reads back
    as a state, else computed (the case's first stage, through a temporary folder; the state is
    written atomically). Returns ``{"path", "error", "unstable"}``; a failure is returned, not
    raised, and recorded by every run of the group."""
    os.environ.setdefault("RAYON_NUM_THREADS", str(threads))
    from . import api
    from ._core import UnstableError, state_info

    path = Path(states_dir) / f"{key}.bin"
    try:
        state_info(str(path))
        return {"path": str(path), "error": "", "unstable": False}
    except Exception:  # noqa: BLE001 - missing, truncated, another version's: computed again
        pass
    tmp = Path(states_dir) / f".tmp-{key}-{uuid.uuid4().hex[:8]}"
    try:
        api.run(case, tmp, progress=False, save_state=path)
        return {"path": str(path), "error": "", "unstable": False}
    except UnstableError as e:
        return {"path": None, "error": f"gravity state: {_first_line(e)}", "unstable": True}
    except Exception as e:  # noqa: BLE001
        return {"path": None, "error": f"gravity state: {type(e).__name__}: {_first_line(e)}", "unstable": False}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def execute(run: dict, runs_dir: str, edp: dict, threads: int = 1, state: dict | None = None) -> dict:
    """Run one resolved case into ``runs_dir/<key>/`` (through a temporary folder renamed when
    complete) and return its row. A failure of the run is part of the row, never raised.
    ``state``: the result of :func:`gravity_state` for the run's group, to start from."""
    os.environ.setdefault("RAYON_NUM_THREADS", str(threads))  # before the engine's pool starts
    from . import api
    from ._core import InputError as CoreInputError
    from ._core import UnstableError

    key = run["key"]
    final = Path(runs_dir) / key
    done = _read_row(final)
    if done is not None:  # another attempt finished it meanwhile
        return done
    tmp = Path(runs_dir) / f".tmp-{key}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    (tmp / "case.json").write_text(json.dumps(run["case"], indent=1, sort_keys=True))
    row = {"key": key, "index": run["index"], **run["columns"], "status": "done", "error": ""}
    start = time.perf_counter()
    unstable = False
    try:
        if state is not None and state["path"] is None:  # the group's gravity stage failed: so does this run
            row.update(status="failed", error=state["error"])
            unstable = state["unstable"]
        elif state is not None:
            try:
                api.run(run["case"], tmp, progress=False, initial_state=state["path"])
            except CoreInputError as e:
                if not str(e).startswith("initial_state = "):
                    raise
                api.run(run["case"], tmp, progress=False)  # the engine found the models differ: run whole
        else:
            api.run(run["case"], tmp, progress=False)
    except UnstableError as e:
        row.update(status="failed", error=_first_line(e))
        unstable = True
    except Exception as e:  # noqa: BLE001 - every failure of a run is recorded, none stops the sweep
        row.update(status="failed", error=f"{type(e).__name__}: {_first_line(e)}")
    row["wall_time_s"] = time.perf_counter() - start
    try:
        row.update(demands(tmp, edp, unstable))
    except Exception as e:  # noqa: BLE001
        row.update(status="failed", error=row["error"] or f"demands: {type(e).__name__}: {_first_line(e)}")
    row["host"] = os.uname().nodename
    _write_atomic(tmp / "run.json", json.dumps(_jsonable(row), indent=1, sort_keys=True))
    try:
        os.rename(tmp, final)
    except OSError:  # a finished folder is there: another attempt won; keep its files, drop ours
        shutil.rmtree(tmp, ignore_errors=True)
        return _read_row(final) or row
    return row


def _first_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def _jsonable(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _read_row(folder: Path) -> dict | None:
    try:
        return json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return None


def demands(run_dir: Path, edp: dict, unstable: bool = False) -> dict:
    """Engineering demand parameters of a finished (or stopped) run from its summary.json and
    sensor histories, from the record's start (:func:`exdem.post.default_start`) on:

    * ``pga_m_s2``: the largest PGA of the run's applied motions (summary.json ``motions``);
    * ``peak_surface_accel_m_s2``: max |a_x| of sensor ``edp.surface`` (absolute acceleration);
    * ``peak_drift``: max |d(t) − d(t₀)|, d = (u_x,top − u_x,bottom) / h, sensors ``edp.drift``,
      h = ``edp.drift_height`` or the sensors' reference height difference;
    * ``residual_drift``: |mean of d(t) − d(t₀) over the last 10 % of the rows|;
    * ``broken_fraction``: broken links (tension + shear) / links;
    * ``collapse``: peak_drift ≥ ``edp.collapse_drift`` (10 % by default), or the run stopped
      unstable (an UnstableError: a non-finite state, a step moving an element more than its
      radius, an element leaving the model's domain).
    """
    from .post import default_start, read_sensor

    out: dict[str, Any] = {}
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {}
    motions = summary.get("motions") or []
    pgas = [m["pga"] for m in motions if m.get("pga") is not None]
    out["pga_m_s2"] = max(pgas) if pgas else None
    out["pga_g"] = out["pga_m_s2"] / G if pgas else None
    out["scale_applied"] = motions[0].get("scale") if motions else None
    start = default_start(summary)[0] if summary else 0.0
    sensors = {s["name"]: s for s in summary.get("sensors", [])}
    surface = edp.get("surface") or ("surface" if "surface" in sensors else None)
    out["peak_surface_accel_m_s2"] = None
    if surface and (run_dir / f"sensor_{surface}.csv").is_file():
        s = _sensor(run_dir, surface, read_sensor)
        keep = s["time"] >= start - 1e-12
        out["peak_surface_accel_m_s2"] = float(np.max(np.abs(s["ax"][keep]))) if keep.any() else None
    pair = edp.get("drift") or next(([n, s["drift_below"]] for n, s in sensors.items() if s.get("drift_below")), None)
    out["peak_drift"] = out["residual_drift"] = None
    if pair and all((run_dir / f"sensor_{n}.csv").is_file() for n in pair):
        top, bottom = (_sensor(run_dir, n, read_sensor) for n in pair)
        h = edp.get("drift_height") or (sensors[pair[0]]["z"] - sensors[pair[1]]["z"])
        n = min(len(top["time"]), len(bottom["time"]))
        t = top["time"][:n]
        d = (top["ux"][:n] - bottom["ux"][:n]) / h
        keep = t >= start - 1e-12
        if keep.sum() >= 1:
            d = d[keep] - np.interp(start, t, d)
            out["peak_drift"] = float(np.max(np.abs(d)))
            tail = max(1, int(math.ceil(RESIDUAL_SHARE * d.size)))
            out["residual_drift"] = float(abs(np.mean(d[-tail:])))
    links = summary.get("links") or 0
    broken = summary.get("broken_links") or {}
    out["broken_fraction"] = (broken.get("tension", 0) + broken.get("shear", 0)) / links if links else None
    limit = float(edp.get("collapse_drift", DEFAULT_COLLAPSE_DRIFT))
    drift_collapse = out["peak_drift"] is not None and (not math.isfinite(out["peak_drift"]) or out["peak_drift"] >= limit)
    out["collapse"] = bool(unstable or drift_collapse)
    out["collapse_by"] = "unstable" if unstable else ("drift" if drift_collapse else "")
    out["engine_wall_time_s"] = summary.get("wall_time_s")
    return out


def _sensor(run_dir: Path, name: str, read_sensor) -> dict:
    """A sensor history; non-finite rows (the step where a run blew up) are kept as they are."""
    return read_sensor(run_dir / f"sensor_{name}.csv")


# ---------------------------------------------------------------------------------------------
# The sweep on a Dask cluster
# ---------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _lock(out: Path):
    out.mkdir(parents=True, exist_ok=True)
    fh = open(out / ".sweep.lock", "w")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise InputError(f"--out {out}: another exdem sweep is writing into this folder") from None
    try:
        yield
    finally:
        fh.close()


def _columns(run: Run, sweep: Sweep) -> dict:
    cols = {"record": run.record or ""}
    for a, v in run.values.items():
        if a in ("pga", "sa"):
            cols[a] = str(v)  # as given: "0.3g" or a number of m/s²; `im` holds m/s²
        elif a != "record":
            cols[a] = v if isinstance(v, (int, float, str, bool)) else json.dumps(v)
    cols["im_name"] = run.im_name
    cols["im"] = run.im
    return cols


def _task(run: Run, sweep: Sweep) -> dict:
    return {"key": run.key, "index": run.index, "case": run.case, "columns": _columns(run, sweep)}


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def run_sweep(
    sweep_path: str | Path,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int = 1,
    host: str = "127.0.0.1",
    retry_failed: bool = False,
    progress: bool = True,
    client=None,
) -> "pandas.DataFrame":  # noqa: F821
    """Run every unfinished run of a sweep and return the results table (also written to
    ``out/results.csv`` and ``out/results.parquet``). ``scheduler``: the address of a running
    Dask scheduler (``tcp://host:port``); otherwise a LocalCluster of ``workers`` processes (the
    machine's cores) on ``host``. ``client``: a ``distributed.Client`` to use instead."""
    for name, value in (("--workers", workers), ("--threads", threads)):
        if value is not None and not (isinstance(value, int) and value >= 1):
            raise InputError(f"{name} = {value}: must be a whole number >= 1")
    sweep = load_sweep(sweep_path)
    runs = resolve_runs(sweep)
    out = Path(out)
    with _lock(out):
        runs_dir = out / "runs"
        runs_dir.mkdir(exist_ok=True)
        for stale in [*runs_dir.glob(".tmp-*"), *(out / "states").glob(".tmp-*")]:  # left by a killed worker or sweep
            shutil.rmtree(stale, ignore_errors=True)
        todo = []
        for r in runs:
            row = _read_row(runs_dir / r.key)
            if row is None or (retry_failed and row.get("status") == "failed"):
                if (runs_dir / r.key).exists():
                    _remove(runs_dir / r.key)
                todo.append(r)
        _write_atomic(out / "sweep.json", json.dumps(_sweep_info(sweep, runs), indent=1))
        say = _Progress(len(runs), len(runs) - len(todo), progress)
        lost: dict[str, str] = {}
        if todo:
            try:
                with _client(client, scheduler, workers, threads, host) as c:
                    say.dashboard(c)
                    lost = _submit_all(c, todo, sweep, runs_dir, threads, say)
            except BaseException:  # Ctrl-C, SIGTERM, a lost scheduler: the table still has what finished
                write_results(out, runs, {})
                raise
        say.finish()
        for stale in runs_dir.glob(".tmp-*"):  # attempts of workers that died (their runs were redone)
            shutil.rmtree(stale, ignore_errors=True)
        df = write_results(out, runs, lost)
        df.attrs["submitted"] = len(todo)
        return df


def _remove(folder: Path) -> None:
    trash = folder.with_name(f".tmp-{folder.name}-removed-{uuid.uuid4().hex[:8]}")
    os.rename(folder, trash)
    shutil.rmtree(trash, ignore_errors=True)


@contextlib.contextmanager
def _client(client, scheduler, workers, threads, host):
    import logging

    from distributed import Client, LocalCluster

    if client is not None:
        yield client
        return
    if scheduler:
        with Client(scheduler, timeout="30s") as c:
            yield c
        return
    workers = workers or default_workers()
    dashboard = f"{host}:0"  # the scheduler's HTTP server (the dashboard with bokeh) on a free port of host
    with LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host=host, scheduler_port=0,
        dashboard_address=dashboard, silence_logs=logging.ERROR, env={"RAYON_NUM_THREADS": str(threads)},
    ) as cluster, Client(cluster) as c:  # fmt: skip
        yield c


def _has_bokeh() -> bool:
    from importlib.util import find_spec

    return find_spec("bokeh") is not None


def _submit_all(client, todo: list[Run], sweep: Sweep, runs_dir: Path, threads: int, say) -> dict[str, str]:
    from distributed import wait

    futures = {}
    states = {}  # gravity key -> the future of its state task, one per distinct model
    # Task keys new to this call: a scheduler that has not yet dropped an earlier sweep's task of
    # the same key would hand back that task's old result instead of running it again.
    batch = uuid.uuid4().hex[:8]
    states_dir = runs_dir.parent / "states"
    for r in todo:
        g = gravity_key(r.case) if sweep.shared_gravity and len(sweep.base.get("stage") or []) > 1 else None
        if g is not None and g not in states:
            states_dir.mkdir(exist_ok=True)
            states[g] = client.submit(gravity_state, r.case, str(states_dir.resolve()), g, threads, key=f"exdem-gravity-{g}-{batch}", pure=False)
        state = states.get(g)
        f = client.submit(execute, _task(r, sweep), str(runs_dir.resolve()), sweep.edp, threads, state, key=f"exdem-run-{r.key}-{batch}", pure=False)
        futures[f] = r
    lost = {}
    pending = set(futures)
    while pending:
        try:
            done, pending = wait(pending, timeout=1.0, return_when="FIRST_COMPLETED")
        except TimeoutError:  # nothing finished this second
            done = set()
        for f in done:
            r = futures[f]
            if f.status == "finished":
                row = f.result()
                say.finished(row.get("status") == "failed", row.get("wall_time_s"))
            else:
                lost[r.key] = f"{type(f.exception()).__name__}: {_first_line(f.exception())}"
                say.finished(True, None)
        try:  # tasks a worker holds, at most as many as it has threads (the rest wait there)
            threads_of = client.nthreads()
            running = sum(min(len(v), threads_of.get(w, 1)) for w, v in client.processing().items())
        except Exception:  # noqa: BLE001 - a display only
            running = None
        try:
            slots = sum(client.nthreads().values())
        except Exception:  # noqa: BLE001
            slots = 1
        say.update(running, slots)
    return lost


class _Progress:
    """One live line on stderr: done / running / failed / left, ETA (a new line every 10 s when
    stderr is not a terminal)."""

    def __init__(self, total: int, skipped: int, enabled: bool):
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.done = self.failed = 0
        self.walls: list[float] = []
        self.t0 = time.monotonic()
        self.last = 0.0
        self.tty = sys.stderr.isatty()
        self.running = 0
        self.last_done = self.t0
        if enabled:
            print(f"sweep: {total} runs, {skipped} finished before, {total - skipped} to run", file=sys.stderr, flush=True)

    def dashboard(self, client) -> None:
        if not self.enabled:
            return
        link = client.dashboard_link if _has_bokeh() else None
        where = client.scheduler.address if client.scheduler else "?"
        print(f"sweep: scheduler {where}, {len(client.nthreads())} workers" + (f", dashboard {link}" if link else " (no dashboard: bokeh is not installed)"), file=sys.stderr, flush=True)

    def finished(self, failed: bool, wall) -> None:
        self.last_done = time.monotonic()
        self.done += 1
        self.failed += failed
        if wall:
            self.walls.append(wall)

    def update(self, running, slots: int = 1) -> None:
        self.running = running if running is not None else self.running
        now = time.monotonic()
        if not self.enabled or now - self.last < (0.5 if self.tty else 10.0):
            return
        self.last = now
        left = self.total - self.skipped - self.done
        eta = ""
        if self.walls and left:
            # Rounds of `slots` runs of the mean wall time, less what the current round has run.
            rounds = math.ceil(left / max(1, slots))
            eta = f", ETA {_hms(max(0.0, float(np.mean(self.walls)) * rounds - (now - self.last_done)))}"
        line = f"sweep: {self.skipped + self.done}/{self.total} done ({self.failed} failed), {self.running} running, {left} left{eta}"
        print(("\r" + line + "\x1b[K") if self.tty else line, end="" if self.tty else "\n", file=sys.stderr, flush=True)

    def finish(self) -> None:
        if self.enabled:
            if self.tty and self.last:
                print(file=sys.stderr)
            print(f"sweep: {self.skipped + self.done}/{self.total} done ({self.failed} failed now) in {_hms(time.monotonic() - self.t0)}", file=sys.stderr, flush=True)


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def _sweep_info(sweep: Sweep, runs: list[Run]) -> dict:
    return {
        "name": sweep.name,
        "sweep_file": str(sweep.path),
        "case": str(sweep.case_path),
        "axes": sweep.axis_names,
        "intensity": {**sweep.intensity, "measure": runs[0].im_name if runs else "scale"},
        "edp": {**sweep.edp, "collapse_drift": sweep.edp.get("collapse_drift", DEFAULT_COLLAPSE_DRIFT)},
        "runs": [{"index": r.index, "key": r.key, "record": r.record, "values": r.values} for r in runs],
    }


RESULT_COLUMNS = (
    "index", "key", "record", "im_name", "im", "scale_applied", "pga_m_s2", "pga_g", "peak_surface_accel_m_s2",
    "peak_drift", "residual_drift", "broken_fraction", "collapse", "collapse_by", "wall_time_s", "status", "error",
)  # fmt: skip


def write_results(out: Path, runs: list[Run], lost: dict[str, str] | None = None):
    """Rebuild ``results.csv`` / ``results.parquet`` from the run folders: one row per run of the
    sweep (a run without a finished folder: status ``failed`` with why, or ``not run``)."""
    import pandas as pd

    rows = []
    for r in runs:
        row = _read_row(out / "runs" / r.key)
        if row is None:
            row = {"key": r.key, "index": r.index, **_columns(r, None), "status": "failed" if lost and r.key in lost else "not run",
                   "error": (lost or {}).get(r.key, "")}  # fmt: skip
        rows.append(row)
    df = pd.DataFrame(rows)
    axes = [c for r in runs for c in r.values if c != "record"]
    order = [c for c in RESULT_COLUMNS[:3] if c in df] + [c for c in dict.fromkeys(axes) if c in df]
    order += [c for c in RESULT_COLUMNS[3:] if c in df and c not in order]
    order += [c for c in df.columns if c not in order]
    df = df[order].sort_values("index").reset_index(drop=True)
    for c in ("collapse",):
        if c in df:
            df[c] = df[c].astype("boolean")
    tmp = out / f".results.{uuid.uuid4().hex[:8]}"
    df.to_csv(f"{tmp}.csv", index=False)
    os.replace(f"{tmp}.csv", out / "results.csv")
    df.to_parquet(f"{tmp}.parquet", index=False)
    os.replace(f"{tmp}.parquet", out / "results.parquet")
    return df
