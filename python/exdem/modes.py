"""Modal analysis of the linearised model: natural periods and mode shapes.

The stiffness K is the operator every law gives for the critical step (``Simulation.stiffness
_product``), linearised about the state the case builds (the reference configuration, nothing
cracked), assembled column by column on the free dofs; the mass is the lumped element mass (and
rotary inertia). Dofs that no law stiffens (an element's rotation under the elastic-wave law,
which puts no moment on it) are left out. The generalised problem K φ = ω² M φ is solved densely
(scipy), so the model is limited to ``MAX_DOFS`` free dofs.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import scipy.linalg

from ._core import InputError
from .api import Simulation

MAX_DOFS = 12000


def modes(case: str | Path | Mapping[str, Any], count: int = 6) -> dict:
    """The `count` lowest modes: ``frequency_hz``, ``period_s`` (count,), ``shape`` (count, n, 3)
    — x, z, rotation per element, each mode scaled to a largest translation of 1 — and
    ``free_dofs``, the number of dofs in the eigenproblem."""
    if not (isinstance(count, int) and count >= 1):
        raise InputError(f"modes count = {count}: must be an integer >= 1")
    sim = Simulation(case)
    n = sim.n
    held = sim._sim.prescribed
    candidates = [(i, d) for i in range(n) for d in range(3) if not held[i] & (1 << d)]
    if len(candidates) > MAX_DOFS:
        raise InputError(f"modes: the model has {len(candidates)} free dofs; at most {MAX_DOFS} for the dense eigensolver")
    flat = np.array([3 * i + d for i, d in candidates])
    columns = np.empty((len(candidates), len(candidates)))
    probe = np.zeros(3 * n)
    for k, j in enumerate(flat):
        probe[j] = 1.0
        y, m = sim._sim.stiffness_product(np.ascontiguousarray(probe.reshape(n, 3)[:, :2]), np.ascontiguousarray(probe.reshape(n, 3)[:, 2]))
        probe[j] = 0.0
        columns[:, k] = np.column_stack([y, m]).ravel()[flat]
    stiffness = 0.5 * (columns + columns.T)
    diagonal = np.diag(stiffness)
    keep = np.nonzero(diagonal > 1e-12 * diagonal.max())[0]
    if len(keep) < count:
        raise InputError(f"modes count = {count}: the model has only {len(keep)} stiffened free dofs")
    mass = np.array([sim.mass[i] if d < 2 else sim._sim.inertia[i] for i, d in candidates])[keep]
    values, vectors = scipy.linalg.eigh(stiffness[np.ix_(keep, keep)], np.diag(mass), subset_by_index=[0, count - 1])
    omega = np.sqrt(np.maximum(values, 0.0))
    shape = np.zeros((count, n, 3))
    for k, dof in enumerate(np.array(candidates)[keep]):
        shape[:, dof[0], dof[1]] = vectors[k, :]
    for mode in shape:
        largest = np.abs(mode[:, :2]).max()
        if largest > 0:
            mode /= largest
    return {"frequency_hz": omega / (2 * np.pi), "period_s": 2 * np.pi / np.where(omega > 0, omega, np.nan), "shape": shape, "free_dofs": len(keep), "reference": sim.reference}


def write(result: dict, out: Path) -> list[Path]:
    """``modes.csv`` (mode, frequency, period) and ``modes.vtp`` (the elements at their reference
    positions with one vector field per mode, ``mode_1`` …; warp by vector in ParaView; the
    model's z is VTK's y)."""
    out.mkdir(parents=True, exist_ok=True)
    table = out / "modes.csv"
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mode", "frequency_hz", "period_s"])
        for k, (fr, t) in enumerate(zip(result["frequency_hz"], result["period_s"])):
            w.writerow([k + 1, repr(float(fr)), repr(float(t))])
    x = result["reference"]
    n = len(x)
    points = " ".join(f"{p[0]!r} {p[1]!r} 0" for p in x)
    fields = "".join(
        f'<DataArray type="Float64" Name="mode_{k + 1}" NumberOfComponents="3" format="ascii">'
        + " ".join(f"{u[0]!r} {u[1]!r} 0" for u in mode)
        + "</DataArray>\n"
        for k, mode in enumerate(result["shape"])
    )
    vtp = out / "modes.vtp"
    text = (
        '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian">\n<PolyData>\n'
        f'<Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">\n'
        f'<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">{points}</DataArray></Points>\n'
        f'<Verts><DataArray type="Int64" Name="connectivity" format="ascii">{" ".join(map(str, range(n)))}</DataArray>'
        f'<DataArray type="Int64" Name="offsets" format="ascii">{" ".join(map(str, range(1, n + 1)))}</DataArray></Verts>\n'
        f"<PointData>{fields}</PointData>\n</Piece>\n</PolyData>\n</VTKFile>\n"
    )
    # Written whole to a temporary name and renamed: an interrupted write leaves no torn file.
    partial = vtp.with_suffix(".vtp.partial")
    partial.write_text(text)
    partial.replace(vtp)
    return [table, vtp]
