"""``seismic.ssi_linear``: a frame on a layered deposit, nothing breaking, against an independent
finite-element model of the same system (exdem.plane_fe).

The system is the default demo's (examples/site_response) without its bars and strengths, with
finer soil (r = 0.25 m everywhere; 0.5 m makes the foundation far too stiff, docs/verification.md):
a 40 m wide deposit of 6.2 m of soft clay (V_s ≈ 155 m/s) over 8.55 m of dense gravel (V_s ≈ 310
m/s) above the held base row, and a concrete portal frame (footings 1.8 × 0.6 m in pockets of
the clay, columns and beam 0.6 m, plane strain) linked to the clay by the footing interface law
(strengths out of reach). Side columns tied (periodic), base rigid. Compared: the frame's sway
frequency on the soil, from a pluck (the beam given a sideways velocity, base held, no damping:
the mean spacing of the drift's upward zero crossings over PLUCK s), and the beam's total
acceleration under a Ricker base acceleration with mass-proportional damping of ζ = 5 % at the
deposit's first frequency (the same α in both models).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from . import plane_fe
from .api import Simulation
from .modes import tied_modes
from .verification import case

WIDTH, TOP, LAYER = 40.0, 15.0, 8.8  # m
SOILS = {"gravel": (5.0e8, 0.3, 2000.0), "clay": (1.17e8, 0.35, 1800.0)}
CONCRETE = (2.5e10, 0.2, 2400.0)
RICKER = {"frequency": 4.0, "delay": 0.4, "amplitude": 1.0}  # Hz, s, m/s²
DURATION = 2.0
PLUCK = 1.5  # s of free sway
PLUCK_VELOCITY = 0.01  # m/s given to the beam
# Mass-proportional damping α (1/s): ζ = α/(4π f) = 5 % at the deposit's first frequency, 4.6 Hz
# (two layers over a rigid base: tan(ω H1/V1) tan(ω H2/V2) = ρ1 V1/(ρ2 V2)).
MASS_DAMPING = 4 * np.pi * 4.6 * 0.05
SAMPLE = 2e-3  # s between velocity samples; accelerations by central differences of them
MODES = 12
# The soil's element radii (m) and the link gap tolerance (m), which joins the footings to the clay
# under and beside them.
GRAVEL_RADIUS, CLAY_RADIUS, GAP = 0.25, 0.25, 0.5
BASE = GRAVEL_RADIUS  # m: the held bottom row's centres; the model is rigid below them
SIDE = 2.1 * max(GRAVEL_RADIUS, CLAY_RADIUS)  # m: the tied side columns, one element per row
FRAME_OUTLINE = [
    [16.1, 14.167], [17.9, 14.167], [17.9, 14.767], [17.3, 14.767], [17.3, 18.15], [22.7, 18.15],
    [22.7, 14.767], [22.1, 14.767], [22.1, 14.167], [23.9, 14.167], [23.9, 14.767], [23.3, 14.767],
    [23.3, 18.75], [16.7, 18.75], [16.7, 14.767], [16.1, 14.767],
]  # fmt: skip
BEAM = (16.6, 18.1, 23.4, 19.0)
FOOTINGS = ((16.0, 14.0, 18.0, 14.8), (22.0, 14.0, 24.0, 14.8))


def ricker(t: np.ndarray) -> np.ndarray:
    arg = (np.pi * RICKER["frequency"] * (t - RICKER["delay"])) ** 2
    return RICKER["amplitude"] * (1 - 2 * arg) * np.exp(-arg)


def model_case(loading: str = "ricker") -> dict:
    """The exdem model: `loading` "ricker" (the base driven in x, mass damping) or "pluck" (the
    base held, no damping; the caller gives the beam its velocity)."""
    t = np.arange(0.0, DURATION + 1e-9, 1e-3)
    material = lambda name, e, nu, rho: {"name": name, "E": e, "nu": nu, "rho": rho, "tensile_strength": 1e10, "cohesion": 1e10}  # noqa: E731
    clay = [[0.0, LAYER], [WIDTH, LAYER], [WIDTH, TOP], [24.0, TOP], [24.0, 14.2], [22.0, 14.2], [22.0, TOP],
            [18.0, TOP], [18.0, 14.2], [16.0, 14.2], [16.0, TOP], [0.0, TOP]]  # fmt: skip
    if loading == "ricker":
        bcs = [{"group": "base", "kind": "fixed", "dofs": ["z", "rot"]}, {"group": "base", "kind": "acceleration", "dofs": ["x"], "table": {"time": t, "value": ricker(t)}}]
        stage = {"name": "shaking", "duration": DURATION, "mass_damping": MASS_DAMPING}
    else:
        bcs = [{"group": "base", "kind": "fixed"}]
        stage = {"name": "pluck", "duration": PLUCK}
    return {
        "title": f"seismic.ssi_linear: frame on a layered deposit, linear, {loading}",
        "model": {"plane": "strain", "gravity": [0.0, 0.0]},
        "material": [material("gravel", *SOILS["gravel"]), material("clay", *SOILS["clay"]), material("concrete", *CONCRETE)],
        "region": [
            {"name": "gravel", "material": "gravel", "packing": "hexagonal", "rectangle": [0.0, 0.0, WIDTH, LAYER], "radius": GRAVEL_RADIUS},
            {"name": "clay", "material": "clay", "packing": "hexagonal", "polygon": clay, "radius": CLAY_RADIUS},
            {"name": "frame", "material": "concrete", "packing": "hexagonal", "polygon": FRAME_OUTLINE, "radius": 0.1},
        ],
        "group": [
            {"name": "base", "box": [-1.0, -1.0, WIDTH + 1, 1.2 * BASE]},
            {"name": "left", "box": [-1.0, 1.2 * BASE, SIDE, TOP]},
            {"name": "right", "box": [WIDTH - SIDE, 1.2 * BASE, WIDTH + 1, TOP]},
            {"name": "beam", "region": "frame", "box": list(BEAM)},
            {"name": "footings", "region": "frame", "box": [16.0, 14.0, 24.0, 14.8]},
        ],
        "tie": [{"a": "left", "b": "right"}],
        "links": {"gap_tolerance": GAP},
        "laws": {
            "elastic_wave": {"regions": ["gravel", "clay", "frame"], "rotation_tie": 1.0},
            "interface": {"between": [["frame", "clay"]], "tensile_strength": 1e10, "cohesion": 1e10},
        },
        "bc": bcs,
        "time": {"safety": 0.5},
        "stage": [stage],
    }  # fmt: skip


def sway_frequency(t: np.ndarray, drift: np.ndarray) -> float:
    """The mean frequency of the upward zero crossings of the drift (linear interpolation)."""
    d = drift - drift.mean()
    up = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
    crossings = t[up] - d[up] * (t[up + 1] - t[up]) / (d[up + 1] - d[up])
    return float((len(crossings) - 1) / (crossings[-1] - crossings[0])) if len(crossings) > 2 else 0.0


def _sampled(sim: Simulation, record, duration_steps: int) -> tuple[np.ndarray, np.ndarray]:
    chunk = max(int(round(SAMPLE / sim.dt)), 1)
    t, values = [sim.time], [record(sim)]
    for _ in range(0, duration_steps, chunk):
        sim.step(chunk)
        t.append(sim.time)
        values.append(record(sim))
    return np.array(t), np.array(values)


@functools.lru_cache(maxsize=None)
def model_run() -> dict:
    sim = Simulation(model_case("pluck"))
    omega, _, _, _ = tied_modes(sim, MODES)
    g = sim.groups
    beam, footings = g["beam"], g["footings"]
    mean = lambda field, group: float(sim.mass[group] @ field[group, 0] / sim.mass[group].sum())  # noqa: E731
    v = sim.velocity
    v[beam, 0] = PLUCK_VELOCITY
    sim.velocity = v
    tp, drift = _sampled(sim, lambda s: mean(s.displacement, beam) - mean(s.displacement, footings), sim.use_stage("pluck"))
    sim = Simulation(model_case("ricker"))
    steps = sim.use_stage("shaking")
    t, velocity = _sampled(sim, lambda s: mean(s.velocity, beam), steps)
    return {"frequency": sway_frequency(tp, drift), "frequencies": omega / (2 * np.pi), "time": t, "velocity": velocity, "pluck_time": tp, "drift": drift, "elements": sim.n, "steps": steps, "dt": sim.dt}


def _fe_rectangles() -> tuple[list, list]:
    soil = [(0.0, BASE, WIDTH, 14.2), (0.0, 14.2, 16.0, TOP), (18.0, 14.2, 22.0, TOP), (24.0, 14.2, WIDTH, TOP)]
    frame = [(16.0, 14.2, 18.0, 14.8), (22.0, 14.2, 24.0, 14.8), (16.7, 14.8, 17.3, 18.75), (22.7, 14.8, 23.3, 18.75), (17.3, 18.15, 22.7, 18.75)]
    return soil, frame


def _inside(points: np.ndarray, rects) -> np.ndarray:
    return np.any([(points[:, 0] > r[0]) & (points[:, 0] < r[2]) & (points[:, 1] > r[1]) & (points[:, 1] < r[3]) for r in rects], axis=0)


@functools.lru_cache(maxsize=None)
def fe_run(soil_cell: float = 0.5, frame_cell: float = 0.15, dt: float = 1e-3) -> dict:
    """The finite-element model of the same system: 9-node plane-strain cells (soil_cell in the
    soil, frame_cell where the frame is), frame and clay sharing nodes (perfect bond), the
    nominal footing outline filling its pocket's lower 0.6 m; periodic sides, held base."""
    soil, frame = _fe_rectangles()
    mesh = plane_fe.rectangles_mesh(soil + frame, [soil_cell] * len(soil) + [frame_cell] * len(frame), z_lines=(LAYER,))
    centre = plane_fe.cell_centres(mesh)
    in_frame = _inside(centre, frame)
    props = np.where(in_frame[:, None], CONCRETE, np.where((centre[:, 1] < LAYER)[:, None], SOILS["gravel"], SOILS["clay"]))
    k, m = plane_fe.continuum(mesh, props[:, 0], props[:, 1], 1.0, props[:, 2], plane="strain")
    # Lumped node masses of the full mesh (before the sides are tied).
    full_lumped = np.asarray(m.sum(axis=1)).ravel()[0::2]
    p = plane_fe.tie_sides(mesh, 0.0, WIDTH)
    k, m = (p.T @ k @ p).tocsr(), (p.T @ m @ p).tocsr()
    # Free dofs in the reduced space: all but those of base nodes.
    base = (np.abs(mesh.nodes[:, 1] - BASE) < 1e-9).astype(float)
    held = (p.T @ np.repeat(base, 2)) > 0
    free = np.flatnonzero(~held)
    kf, mf = k[free][:, free], m[free][:, free]
    unit_x = np.zeros(k.shape[0])
    unit_x[0::2] = 1.0
    # Relative to the rigid base: M ü_r + K u_r = −M ι a_g.
    load = -(m @ unit_x)[free]
    nodes_beam = _inside(mesh.nodes, [BEAM])
    nodes_footing = _inside(mesh.nodes, FOOTINGS) & _inside(mesh.nodes, frame)

    def mean_x(selected):
        w = np.where(selected, full_lumped, 0.0)
        full = np.zeros(2 * len(w))
        full[0::2] = w / w.sum()
        return (p.T @ full)[free]

    record = np.vstack([mean_x(nodes_beam), mean_x(nodes_footing)])
    values = scipy.sparse.linalg.eigsh(kf.tocsc(), k=MODES, M=mf.tocsc(), sigma=0.0, which="LM", return_eigenvectors=False)
    # The pluck: the beam's nodes given the velocity, base held, no damping.
    tp = np.arange(0.0, PLUCK + 1e-9, dt)
    start = np.zeros(2 * len(mesh.nodes))
    start[0::2] = np.where(nodes_beam, PLUCK_VELOCITY, 0.0)
    u, _, _ = plane_fe.newmark(kf, mf, np.zeros(len(free)), np.zeros(len(tp)), dt, record, velocity=(p.T @ start)[free])
    t = np.arange(0.0, DURATION + 1e-9, dt)
    _, v, _ = plane_fe.newmark(kf, mf, load, ricker(t), dt, record[:1], mass_damping=MASS_DAMPING)
    # Total velocity: relative plus the base's.
    ground = np.concatenate([[0.0], np.cumsum(0.5 * (ricker(t[1:]) + ricker(t[:-1])) * dt)])
    return {"frequency": sway_frequency(tp, u[:, 0] - u[:, 1]), "frequencies": np.sort(np.sqrt(values)) / (2 * np.pi), "time": t, "velocity": v[:, 0] + ground, "pluck_time": tp, "drift": u[:, 0] - u[:, 1], "nodes": len(mesh.nodes)}


def _acceleration(t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return 0.5 * (t[1:] + t[:-1]), np.diff(v) / np.diff(t)


@case("seismic.ssi_linear")
def ssi_linear() -> dict:
    ex, fe = model_run(), fe_run()
    t, a_model = _acceleration(ex["time"], ex["velocity"])
    _, a_fe = _acceleration(ex["time"], np.interp(ex["time"], fe["time"], fe["velocity"]))
    nrmse = float(np.sqrt(np.mean((a_model - a_fe) ** 2)) / np.sqrt(np.mean(a_fe**2)))
    frequency_error = abs(ex["frequency"] / fe["frequency"] - 1)
    return {
        "measures": f"frame on a layered deposit, linear, tied sides, rigid base under a {RICKER['frequency']:g} Hz Ricker ({ex['elements']} elements, "
        f"{ex['steps']} steps): the larger of the sway frequency's error (pluck: exdem {ex['frequency']:.3f} Hz; tolerance 5 %, "
        f"scaled by 15/5 into one error) and the beam's acceleration NRMSE over {DURATION:g} s (RMS of the difference over the RMS of the reference: {nrmse:.3f}; tolerance 15 %)",
        "reference": fe["frequency"], "measured": ex["frequency"],
        "error": max(3.0 * frequency_error, nrmse), "tolerance": 0.15,
        "source": f"plane-strain finite elements of the same system (9-node cells of 0.5 m in the soil, 0.15 m in the frame, {fe['nodes']} nodes, perfectly "
        f"bonded footings, average-acceleration Newmark at 1 ms)",
        "series": {"time": t, "beam_model": a_model, "beam_fe": a_fe, "pluck_time": ex["pluck_time"], "drift_model": ex["drift"],
                   "drift_fe": np.interp(ex["pluck_time"], fe["pluck_time"], fe["drift"]), "frequencies_model": ex["frequencies"], "frequencies_fe": fe["frequencies"]},
    }  # fmt: skip
