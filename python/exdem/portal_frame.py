"""The reinforced-concrete portal frame of examples/portal_frame and of the ``rc.portal_*``
verification cases: one bay, columns 4 m from the base to the beam axis, beam 6 m between
column axes, members 0.5 m square (model depth 0.5 m), as one hexagonal region of elastic-wave
concrete (tension softening, crushing) with embedded bars.

The bars: each column's bars run from the foundation to the beam's top bars; the beam's bars
run along the beam and are bent down into both columns by HOOK below the beam's soffit, the way
a knee joint is detailed (beam bars hooked into the column, lapping its bars), not stopped
straight in the joint.
"""

from __future__ import annotations

import numpy as np

from .api import Simulation

H, L, D = 4.0, 6.0, 0.5  # column height to the beam axis, span, member depth and width (m)
E, NU, RHO = 2.5e10, 0.2, 2400.0
COVER = 0.05  # face to the centre of the longitudinal bars (m)
BAR_AREA = 1.25e-3  # one face's longitudinal bars in the model depth (m²): 4 × 20 mm
STEEL_E, STEEL_RHO = 2e11, 7850.0
PUSH_SPEED, PUSH_RAMP = 0.08, 0.1  # m/s, s
SETTLE = 0.1  # s of gravity before the push

# The frame outline, an inverted U: columns to the top of the beam, the beam between them.
OUTLINE = [
    [-D / 2, 0], [D / 2, 0], [D / 2, H - D / 2], [L - D / 2, H - D / 2], [L - D / 2, 0],
    [L + D / 2, 0], [L + D / 2, H + D / 2], [-D / 2, H + D / 2],
]  # fmt: skip
HOOK = 0.3  # m: the beam bars' legs below the beam's soffit
# The bars' centrelines (the bars lie at ±(D/2 − cover) from them).
BAR_AXES = {
    "left": [[0.0, 0.0], [0.0, H + D / 2 - COVER]],
    "right": [[L, 0.0], [L, H + D / 2 - COVER]],
    "beam": [[0.0, H - D / 2 - HOOK], [0.0, H], [L, H], [L, H - D / 2 - HOOK]],
}


def radius(rows: int) -> float:
    return D / (2 * rows)


def case(rows: int, loading: str, duration: float, gravity: bool = True, settle: float = SETTLE) -> str:
    """The frame as a case file, `rows` elements across a member, its base held. `loading`:
    "free" (no load, no damping) or "push" (the left joint driven in x at PUSH_SPEED after
    `settle` s, eased in over PUSH_RAMP, local damping 0.3)."""
    return _case(rows, loading, duration, gravity, settle, None)


def shake_case(rows: int, duration: float, amplitude: float, frequency: float) -> str:
    """The frame on a base shaken in x by amplitude·sin(2π f t), held in z and rotation, with
    gravity and mass damping 0.5 1/s."""
    return _case(rows, "shake", duration, True, 0.0, (amplitude, frequency))


def _case(rows: int, loading: str, duration: float, gravity: bool, settle: float, sine) -> str:
    r = radius(rows)
    bars = "".join(_bars(name, axis) for name, axis in BAR_AXES.items())
    supports = ("base", "left.start", "right.start")
    if loading == "shake":
        motion = f"sine = {{ amplitude = {sine[0]}, frequency = {sine[1]} }}\n"
        bcs = "".join(_bc(g, "fixed", 'dofs = ["z", "rot"]\n') + _bc(g, "acceleration", f'dofs = ["x"]\n{motion}') for g in supports)
    else:
        bcs = "".join(_bc(g, "fixed") for g in supports)
    if loading == "push":
        times, speeds = ([0, settle, settle + PUSH_RAMP], [0, 0, PUSH_SPEED]) if settle > 0 else ([0, PUSH_RAMP], [0, PUSH_SPEED])
        ramp = f"{{ time = {times}, value = {speeds} }}"
        bcs += _bc("pushed", "velocity", f'dofs = ["x"]\ntable = {ramp}\n')
    damping = {"free": "", "push": "local_damping = 0.3", "shake": "mass_damping = 0.5"}[loading]
    return f"""
title = "portal frame: {loading}"
[model]
plane = "stress"
depth = {D}
gravity = {"[0, -9.81]" if gravity else "[0, 0]"}
[[material]]
name = "concrete"
E = {E}
nu = {NU}
rho = {RHO}
friction_angle = 35
cohesion = 6e6
tensile_strength = 3e6
compressive_strength = 30e6
[[region]]
name = "frame"
material = "concrete"
packing = "hexagonal"
radius = {r}
polygon = {OUTLINE}
{bars}[laws.bars]
yield_stress = 4e8
hardening = 0.01
rupture_strain = 0.1
E = {STEEL_E}
density = {STEEL_RHO}
[[group]]
name = "base"
region = "frame"
box = [-1, -1, {L + 1}, {1.01 * r}]
[[group]]
name = "pushed"
region = "frame"
box = [{-D / 2}, {H - D / 2}, {D / 2}, {H + D / 2}]
[[group]]
name = "beam_level"
box = [{-D / 2}, {H - D / 2}, {L + D / 2}, {H + D / 2}]
[[wall]]
name = "ground"
from = [-8, -0.07]
to = [{L + 8}, -0.07]
material = "concrete"
[links]
gap_tolerance = 0.01
[laws.element_springs]
linked_pairs = "skip"
[laws.elastic_wave]
breakage = "softening"
fracture_energy = 100
{bcs}
[[stage]]
name = "{loading}"
duration = {duration}
{damping}
[output]
vtk = false
"""


def _bars(name: str, axis: list) -> str:
    return f"""[[bars]]
name = "{name}"
region = "frame"
axis = {axis}
depth = {D}
cover = {COVER}
longitudinal = {{ area = {BAR_AREA}, diameter = 0.02 }}
transverse = {{ area = 1.57e-4, diameter = 0.01, spacing = 0.1 }}
"""


def _bc(group: str, kind: str, extra: str = "") -> str:
    return f'[[bc]]\ngroup = "{group}"\nkind = "{kind}"\n{extra}'


def supports(sim: Simulation) -> np.ndarray:
    """The held base elements and the bars' anchors in the foundation."""
    g = sim.groups
    return np.concatenate([g["base"], g["left.start"], g["right.start"]])


def bar_lines() -> list[tuple[np.ndarray, np.ndarray]]:
    """The longitudinal bars as straight pieces (start, end): each centreline of BAR_AXES offset
    by ±(D/2 − cover), mitred at its corners (as the engine places them)."""
    offset = D / 2 - COVER
    pieces = []
    for axis in BAR_AXES.values():
        a = np.asarray(axis, float)
        d = np.diff(a, axis=0)
        normals = np.column_stack([-d[:, 1], d[:, 0]]) / np.linalg.norm(d, axis=1)[:, None]
        shift = np.empty_like(a)
        shift[0], shift[-1] = normals[0], normals[-1]
        for m in range(1, len(a) - 1):
            mean = normals[m - 1] + normals[m]
            shift[m] = mean / (mean @ normals[m - 1])
        for side in (-1.0, 1.0):
            p = a + side * offset * shift
            pieces.extend(zip(p[:-1], p[1:]))
    return pieces


def longitudinal(sim: Simulation) -> np.ndarray:
    """The bar segments that run along a longitudinal bar (the rest are stirrup legs): both ends
    on the same piece of `bar_lines`."""
    seg = sim.bars["segments"]
    a, b = sim.reference[seg[:, 0]], sim.reference[seg[:, 1]]
    along = np.zeros(len(seg), bool)
    for p, q in bar_lines():
        t = (q - p) / np.linalg.norm(q - p)
        off_a = np.abs((a - p) @ np.array([-t[1], t[0]]))
        off_b = np.abs((b - p) @ np.array([-t[1], t[0]]))
        sa, sb = (a - p) @ t, (b - p) @ t
        length = np.linalg.norm(q - p)
        along |= (off_a < 1e-6) & (off_b < 1e-6) & (np.minimum(sa, sb) > -1e-6) & (np.maximum(sa, sb) < length + 1e-6)
    return along


def running_mean(values: np.ndarray, half: int) -> np.ndarray:
    """The mean over ±half samples, over the samples each window holds at the ends."""
    window = np.ones(2 * half + 1)
    return np.convolve(values, window, mode="same") / np.convolve(np.ones_like(values), window, mode="same")


def pushover(rows: int, push: float, gravity: bool = True, samples: int = 400) -> dict:
    """Drive the left joint in x to `push` (m); sample the joint's displacement (``drift``, m),
    the base shear (N, the x force the frame exerts on the held supports: it drags them along)
    and the first yield of a longitudinal bar. Returns the arrays, the first yield, the yielded
    and ruptured segment counts and the simulation at the end."""
    settle = SETTLE if gravity else 0.0
    sim = Simulation(case(rows, "push", settle + PUSH_RAMP / 2 + push / PUSH_SPEED, gravity, settle))
    held, main_bars = supports(sim), longitudinal(sim)
    steps = sim.use_stage("push")
    chunk = max(steps // samples, 1)
    pushed = sim.groups["pushed"]
    drift, shear, first_yield = [], [], None
    for _ in range(0, steps, chunk):
        sim.step(chunk)
        drift.append(sim.displacement[pushed, 0].mean())
        shear.append(sim.force[held, 0].sum())
        yielded = np.flatnonzero(main_bars & (sim.bars["state"] > 0))
        if first_yield is None and len(yielded):
            where = sim.reference[sim.bars["segments"][yielded[0]]].mean(axis=0)
            first_yield = {"drift_m": drift[-1], "base_shear_N": shear[-1], "at": where.tolist()}
    state = sim.bars["state"]
    return {
        "drift": np.array(drift),
        "base_shear": np.array(shear),
        "first_yield": first_yield,
        "yielded": {"longitudinal": int(np.sum(main_bars & (state == 1))), "stirrup_legs": int(np.sum(~main_bars & (state == 1)))},
        "ruptured": int(np.sum(state == 2)),
        "steps": steps,
        "elements": sim.n,
        "sim": sim,
    }
