"""Modal analysis of the linearised model: natural periods and mode shapes.

The stiffness K is the operator every law gives for the critical step (``Simulation.stiffness
_product``), linearised about the state the case builds (the reference configuration, nothing
cracked), assembled column by column on the free dofs; the mass is the lumped element mass (and
rotary inertia). Dofs that no law stiffens (an element's rotation under the elastic-wave law,
which puts no moment on it) are left out; `[[tie]]` pairs share their dofs. The generalised problem K φ = ω² M φ is solved by
shift-invert Lanczos on the sparse K (scipy); the model is limited to ``MAX_DOFS`` free dofs (the
assembly probes K one column at a time).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from ._core import InputError
from .api import Simulation

MAX_DOFS = 30000


def stiffness_matrix(sim: Simulation) -> tuple[scipy.sparse.csr_matrix, np.ndarray, np.ndarray]:
    """The linearised stiffness on the stiffened free dofs, symmetrised, as a sparse matrix; their
    lumped masses (or rotary inertias); and the dofs as (element, 0 | 1 | 2 for x, z, rotation)."""
    n = sim.n
    held = sim._sim.prescribed
    candidates = np.array([(i, d) for i in range(n) for d in range(3) if not held[i] & (1 << d)]).reshape(-1, 2)
    if len(candidates) > MAX_DOFS:
        raise InputError(f"modes: the model has {len(candidates)} free dofs; at most {MAX_DOFS}")
    flat = 3 * candidates[:, 0] + candidates[:, 1]
    where = np.full(3 * n, -1)
    where[flat] = np.arange(len(flat))
    rows, cols, vals = [], [], []
    probe = np.zeros((n, 3))
    for k, (i, d) in enumerate(candidates):
        probe[i, d] = 1.0
        y, m = sim._sim.stiffness_product(np.ascontiguousarray(probe[:, :2]), np.ascontiguousarray(probe[:, 2]))
        probe[i, d] = 0.0
        column = np.column_stack([y, m]).ravel()
        hit = np.flatnonzero(column)
        hit = hit[where[hit] >= 0]
        rows.append(where[hit])
        cols.append(np.full(len(hit), k))
        vals.append(column[hit])
    size = len(candidates)
    columns = scipy.sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(size, size)).tocsr()
    stiffness = (0.5 * (columns + columns.T)).tocsr()
    diagonal = stiffness.diagonal()
    # Dofs that no law stiffens (rotations under the elastic-wave law) are left out.
    keep = np.flatnonzero(diagonal > 1e-12 * diagonal.max())
    mass = np.array([sim.mass[i] if d < 2 else sim._sim.inertia[i] for i, d in candidates[keep]])
    return stiffness[keep][:, keep].tocsr(), mass, candidates[keep]


def tie_map(sim: Simulation, dofs: np.ndarray) -> scipy.sparse.csr_matrix:
    """The map P (len(dofs) × r) from the independent dofs to `dofs` under the case's `[[tie]]`
    pairs, which move together in every dof: K → Pᵀ K P, masses → Pᵀ m, shapes → P φ."""
    index = {(int(i), int(d)): k for k, (i, d) in enumerate(dofs)}
    owner = np.arange(len(dofs))
    for a, b in sim._sim.ties:
        for d in range(3):
            if (a, d) in index and (b, d) in index:
                owner[index[(int(b), d)]] = owner[index[(int(a), d)]]
    kept, column = np.unique(owner, return_inverse=True)
    return scipy.sparse.coo_matrix((np.ones(len(dofs)), (np.arange(len(dofs)), column)), shape=(len(dofs), len(kept))).tocsr()


def tied_modes(sim: Simulation, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The lowest modes of the linearised model with its ties: circular frequencies, mode vectors
    on `dofs` (columns), the lumped masses and the dofs of `stiffness_matrix`."""
    stiffness, mass, dofs = stiffness_matrix(sim)
    p = tie_map(sim, dofs)
    if len(mass) < count + 1:
        raise InputError(f"modes count = {count}: the model has only {len(mass)} stiffened free dofs")
    omega, vectors = lowest_modes((p.T @ stiffness @ p).tocsr(), p.T @ mass, count)
    return omega, p @ vectors, mass, dofs


def lowest_modes(stiffness: scipy.sparse.csr_matrix, mass: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The `count` lowest circular frequencies (rad/s, ascending) of K φ = ω² M φ with M =
    diag(mass), and their mode vectors (columns)."""
    # Shift-invert about a small negative shift: the lowest modes, rigid-body ones included.
    shift = -1e-9 * float(np.max(stiffness.diagonal() / mass))
    values, vectors = scipy.sparse.linalg.eigsh(stiffness.tocsc(), k=count, M=scipy.sparse.diags(mass).tocsc(), sigma=shift, which="LM")
    order = np.argsort(values)
    return np.sqrt(np.maximum(values[order], 0.0)), vectors[:, order]


def modes(case: str | Path | Mapping[str, Any], count: int = 6) -> dict:
    """The `count` lowest modes: ``frequency_hz``, ``period_s`` (count,), ``shape`` (count, n, 3)
    — x, z, rotation per element, each mode scaled to a largest translation of 1 — and
    ``free_dofs``, the number of dofs in the eigenproblem."""
    if not (isinstance(count, int) and count >= 1):
        raise InputError(f"modes count = {count}: must be an integer >= 1")
    sim = Simulation(case)
    omega, vectors, mass, dofs = tied_modes(sim, count)
    shape = np.zeros((count, sim.n, 3))
    shape[:, dofs[:, 0], dofs[:, 1]] = vectors.T
    for mode in shape:
        largest = np.abs(mode[:, :2]).max()
        if largest > 0:
            mode /= largest
    return {"frequency_hz": omega / (2 * np.pi), "period_s": 2 * np.pi / np.where(omega > 0, omega, np.nan), "shape": shape, "free_dofs": len(mass), "reference": sim.reference}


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
