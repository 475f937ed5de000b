"""Verification of the reinforced-concrete portal frame (exdem.portal_frame, examples/portal_frame)
against references independent of the particle model:

``rc.portal_stiffness``, ``rc.portal_period``: the lateral stiffness and the first period of
    the linearised model against a fine plane-stress finite-element model of the same outline
    with the same longitudinal bars (exdem.plane_fe, 9-node elements, perfect bond).
``rc.portal_pushover``: the peak base shear of a pushover to 2 % drift against the sway
    mechanism with the nominal moment of the members' fibre section (the engine's section
    analysis, the model's concrete and steel laws).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse.linalg

from . import _core, plane_fe
from . import portal_frame as pf
from .api import Simulation
from .modes import lowest_modes, stiffness_matrix
from .verification import case

ROWS = 6
FE_CELL = 0.025  # m: 20 cells across a member
PUSH = 0.08  # m: 2 % drift
HALF_WINDOW = 6  # samples either side in the running mean of the base shear


def fe_reference(base: float, cell: float = FE_CELL) -> dict:
    """Lateral stiffness (N/m) at the left joint and first period (s) of the frame as a plane-
    stress continuum held along z = ``base``, bars included. The lateral load is spread over the
    left joint in proportion to the nodes' masses; its displacement is their mass-weighted mean."""
    rects = [
        (-pf.D / 2, base, pf.D / 2, pf.H + pf.D / 2),
        (pf.L - pf.D / 2, base, pf.L + pf.D / 2, pf.H + pf.D / 2),
        (pf.D / 2, pf.H - pf.D / 2, pf.L - pf.D / 2, pf.H + pf.D / 2),
    ]
    ends = np.array([p for piece in pf.bar_lines() for p in piece])
    mesh = plane_fe.rectangles_mesh(rects, cell, x_lines=ends[:, 0], z_lines=ends[:, 1])
    k, m = plane_fe.continuum(mesh, pf.E, pf.NU, pf.D, pf.RHO)
    for start, end in pf.bar_lines():
        # Below the held row the model is rigid: the bars start at the base.
        start, end = [start[0], max(start[1], base)], [end[0], max(end[1], base)]
        kb, mb = plane_fe.bar(mesh, start, end, pf.STEEL_E, pf.BAR_AREA, pf.STEEL_RHO)
        k, m = k + kb, m + mb
    free = plane_fe.free_dofs(mesh, lambda x, z: z < base + 1e-9)
    x, z = mesh.nodes[:, 0], mesh.nodes[:, 1]
    joint = np.flatnonzero((np.abs(x) <= pf.D / 2 + 1e-9) & (z >= pf.H - pf.D / 2 - 1e-9))
    lumped = np.asarray(m.sum(axis=1)).ravel()[2 * joint]
    force = np.zeros(k.shape[0])
    force[2 * joint] = lumped / lumped.sum()
    u = plane_fe.static(k, force, free)
    sway = float(np.sum(lumped * u[2 * joint]) / lumped.sum())
    return {"stiffness": 1.0 / sway, "period": float(plane_fe.periods(k, m, free, 1)[0]), "nodes": len(mesh.nodes), "mass": float(np.asarray(m.sum()).ravel()[0] / 2)}


@functools.lru_cache(maxsize=None)
def _elastic(rows: int) -> dict:
    """The model's lateral stiffness (the same load and measure as the reference) and first
    period, from its linearised operator; and the references at two finite-element sizes."""
    sim = Simulation(pf.case(rows, "free", 1e-3, gravity=False))
    stiffness, mass, dofs = stiffness_matrix(sim)
    joint = sim.groups["pushed"]
    rows_x = np.flatnonzero(np.isin(dofs[:, 0], joint) & (dofs[:, 1] == 0))
    force = np.zeros(len(mass))
    force[rows_x] = mass[rows_x] / mass[rows_x].sum()
    u = scipy.sparse.linalg.spsolve(stiffness.tocsc(), force)
    sway = float(np.sum(mass[rows_x] * u[rows_x]) / mass[rows_x].sum())
    omega, _ = lowest_modes(stiffness, mass, 1)
    base = pf.radius(rows)  # the held bottom row's centres: the model is rigid below them
    return {
        "stiffness": 1.0 / sway, "period": float(2 * np.pi / omega[0]), "elements": sim.n, "free_dofs": len(mass),
        "fe": fe_reference(base), "fe_coarse": fe_reference(base, 2 * FE_CELL),
    }  # fmt: skip


def _elastic_case(quantity: str, tolerance: float, what: str, load: str = "") -> dict:
    r = _elastic(ROWS)
    fe, coarse = r["fe"], r["fe_coarse"]
    measured, reference = r[quantity], fe[quantity]
    return {
        "measures": f"{what} of the portal frame's linearised model ({ROWS} rows, {r['elements']} elements and bar nodes, "
        f"{r['free_dofs']} free dofs){load}",
        "reference": reference, "measured": measured, "error": abs(measured - reference) / reference, "tolerance": tolerance,
        "source": f"plane-stress finite elements of the same outline held along the held row's centres (z = r), longitudinal "
        f"bars as perfectly bonded trusses: 9-node cells of {FE_CELL} m ({fe['nodes']} nodes; at {2 * FE_CELL} m: "
        f"{coarse[quantity]:.6g}, {abs(coarse[quantity] / reference - 1):.1e} from it)",
        "series": {"fe_cell_m": np.array([2 * FE_CELL, FE_CELL]), "fe": np.array([coarse[quantity], reference]), "model": np.array([measured])},
    }  # fmt: skip


@case("rc.portal_stiffness")
def portal_stiffness() -> dict:
    return _elastic_case("stiffness", 0.07, "lateral stiffness (N/m)", ", a load in x on the left joint over its mass-weighted sway")


@case("rc.portal_period")
def portal_period() -> dict:
    return _elastic_case("period", 0.05, "first period (s)")


@case("rc.portal_pushover")
def portal_pushover() -> dict:
    run = pf.pushover(ROWS, PUSH, gravity=False)
    smooth = pf.running_mean(run["base_shear"], HALF_WINDOW)
    peak = int(np.argmax(smooth))
    section = _core.rc_section(ROWS, 0.0)
    clear = pf.H - pf.D / 2 - pf.radius(ROWS)  # from the held row's centres to the beam's soffit
    reference = 4.0 * section["nominal_moment"] / clear
    drift = run["drift"] * 100 / pf.H
    return {
        "measures": f"peak base shear (N, running mean over ±{HALF_WINDOW} of {len(smooth)} samples) of a pushover of the left "
        f"joint to {PUSH * 1e3:.0f} mm (2 % drift), no gravity, {ROWS} rows, {run['elements']} elements and bar nodes, "
        f"{run['steps']} steps; peak at {drift[peak]:.2f} % drift, base shear at 2 % {smooth[-1] / 1e3:.0f} kN",
        "reference": reference, "measured": float(smooth[peak]), "error": abs(smooth[peak] - reference) / reference, "tolerance": 0.15,
        "source": f"sway mechanism 4 M_n/h, hinges at the column bases and under the beam, h = {clear:.3f} m; M_n = "
        f"{section['nominal_moment'] / 1e3:.1f} kN·m from the fibre section with the model's laws at an extreme fibre strain of 0.0035",
        "series": {"drift_percent": drift, "base_shear_kN": run["base_shear"] / 1e3, "running_mean_kN": smooth / 1e3},
    }  # fmt: skip
