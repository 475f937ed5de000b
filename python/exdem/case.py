"""Case documents: TOML files or Python dicts with the same keys (see docs/case-format.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np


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


def load_case(case: str | Path | Mapping[str, Any]) -> tuple[str, str]:
    """Return ``(text, format)`` for a case given as a TOML path, TOML text or a dict."""
    if isinstance(case, Mapping):
        return json.dumps(_plain(case)), "json"
    path = Path(case)
    if isinstance(case, Path) or (len(str(case)) < 4096 and "\n" not in str(case)):
        if not path.is_file():
            raise FileNotFoundError(f"case file {str(path)!r} not found")
        return path.read_text(encoding="utf-8"), "toml"
    return str(case), "toml"
