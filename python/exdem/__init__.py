"""exdem — a 2-D Extended Distinct Element Method engine for earthquake engineering.

The engine is written in Rust (``exdem._core``); this package is the user-facing side:

* :class:`Simulation` — build a model from a case (TOML file or dict), step it, and read or write
  the element state as numpy arrays.
* :func:`run` — run every stage of a case and write VTK frames, histories and ``summary.json``.
* :func:`check` — validate a case and describe the model it builds.
* :func:`verify` — the verification suite (closed-form references, measured errors).
* :func:`rc_section` — a fibre analysis of a rectangular RC section with the model's laws
  (nominal and first-yield moments), the capacity estimate of RC members.
"""

from ._core import InputError, UnstableError, __version__, rc_section
from .api import Simulation, check, run, verify
from .case import load_case

__all__ = ["Simulation", "run", "check", "verify", "load_case", "InputError", "UnstableError", "rc_section", "__version__"]
