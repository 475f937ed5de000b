"""Verification cases that live on the Python side (e.g. ground-motion I/O and spectra, which
need numpy/scipy and reference packages). They join the engine's cases in :func:`exdem.verify`
and ``exdem verify``: same fields, same ids namespace.

Register a case with ``@case("family.name")``; the function returns a dict with the keys
``measures, reference, source, measured, error, tolerance`` (and optionally ``series``);
``passed`` is computed here as ``error <= tolerance``.
"""

from __future__ import annotations

import importlib
from typing import Callable

CASES: dict[str, Callable[[], dict]] = {}

# Modules whose import registers cases.
CASE_MODULES: list[str] = ["exdem.seismic_cases", "exdem.run_cases", "exdem.rc_cases", "exdem.ssi_cases"]


def case(case_id: str):
    def register(f: Callable[[], dict]) -> Callable[[], dict]:
        if case_id in CASES:
            raise ValueError(f"verification id {case_id!r} registered twice")
        CASES[case_id] = f
        return f

    return register


def run_case(case_id: str) -> dict:
    r = dict(CASES[case_id]())
    r["id"] = case_id
    r["passed"] = bool(r["error"] <= r["tolerance"])
    r.setdefault("series", {})
    return r


def all_ids() -> list[str]:
    for name in CASE_MODULES:
        importlib.import_module(name)
    return list(CASES)
