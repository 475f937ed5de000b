"""Collapse of a two-level reinforced-concrete frame bent of a double-deck viaduct under a strong
recorded ground motion (the application of Meguro & Hakuno's extended DEM: collapse simulation of
a double-deck bridge). Columns 0.8 m deep, 9 m apart, lower deck beam at 6 m, upper deck beam at
12 m (both 1.0 m deep), on a rigid base shaken in x by a FEMA P695 far-field record. The bent is
the RC model of python/exdem/portal_frame.py: one hexagonal region of elastic-wave concrete
(tension softening, crushing) with embedded bars.

    python examples/double_deck_viaduct/run.py --out results/double_deck_viaduct [--pga 4.903] [--rows 4]

Writes collapse.gif, drift.png, cracks.png and viaduct.json into --out, the engine output into
--out/run.
"""

import argparse
import json
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

import exdem  # noqa: E402
import exdem.motion  # noqa: E402
import exdem.post  # noqa: E402

SPAN, H1, H2 = 9.0, 6.0, 12.0  # column spacing, heights of the deck beam axes (m)
D, D_DECK = 0.8, 1.0  # section depth of the columns and of the deck beams (m); model depth = D
TOP = H2 + D_DECK / 2  # top of the upper beam, where the columns end
E, NU, RHO = 2.5e10, 0.2, 2400.0
F_C, F_T, COHESION = 30e6, 2.5e6, 5e6
F_Y, HARDENING = 4e8, 0.01
COVER = 0.05  # face to the centre of the longitudinal bars (m)
BAR_AREA = 5.0e-3  # one face's bars in the model depth (m²): 10 × 25 mm, 0.8 % of a column section
TIE_SPACING = 0.3  # m: ties of 2 × 12 mm legs, sparse as in the pre-1995 bents
# Mass scaling of the bar nodes: at the steel's density the bond of a bar node sets a step half
# as long as the concrete's; four times it adds 11 % to the bent's mass (README, "Model").
BAR_RHO = 4 * 7850.0
HOOK = 0.5  # m: the beam bars' legs below the beam's soffit, lapping the column bars
# The deck superstructure carried by each beam, as much again as the beam's own mass: a strip of
# deck material resting on the beam between the columns (README, "Model").
DECK_MASS = 9.0 * D_DECK * D * RHO  # kg per deck level
DECK_E = 1e9  # soft: the strip adds mass, not stiffness or strength, to the beam
RSN, COMPONENT = 1111, "a"  # 1995 Kobe, Nishi-Akashi
PGA = 4.903  # m/s² (0.5 g, about the record's own 0.51 g): the default run, in which the upper deck comes down
DAMPING = 0.5  # 1/s, mass-proportional, on the velocity relative to the base: ≈ 2 % at 2 Hz
# Sensors: the base, the frame by storeys and deck levels, the deck strips and the bars (the
# groups whose inertia makes up the base shear).
SENSORS = ("base", "lower_storey", "lower_level", "lower_deck", "upper_storey", "upper_level", "upper_deck", "left", "right", "lower_beam", "upper_beam")
SUPPORTS = ("base", "left.start", "right.start")  # the concrete's bottom row and the column bars' anchors
PUSH_SPEED, PUSH_RAMP = 0.08, 0.1  # m/s, s: the pushover's drive of the lower level
GRAVITY_TIME = 0.5  # the record starts then; the gravity stage ends earlier, on the unbalanced-force ratio
G = 9.81

# The bent's outline: both columns from the base to the top of the upper beam, the lower beam
# between them; the window between the decks is a hole.
OUTLINE = [
    [-D / 2, 0], [D / 2, 0], [D / 2, H1 - D_DECK / 2], [SPAN - D / 2, H1 - D_DECK / 2], [SPAN - D / 2, 0],
    [SPAN + D / 2, 0], [SPAN + D / 2, TOP], [-D / 2, TOP],
]  # fmt: skip
WINDOW = [[D / 2, H1 + D_DECK / 2], [SPAN - D / 2, H1 + D_DECK / 2], [SPAN - D / 2, H2 - D_DECK / 2], [D / 2, H2 - D_DECK / 2]]
# The bars' centrelines; each table's two longitudinal bars lie at ±(D/2 − cover) from them. The
# beam bars use the columns' depth so that their hooks run down the column bars' lines: in the
# 1.0 m beams they lie 0.15 m (centre) from the faces, a lever arm of 0.7 m instead of 0.9 m.
BAR_AXES = {
    "left": [[0.0, 0.0], [0.0, TOP - COVER]],
    "right": [[SPAN, 0.0], [SPAN, TOP - COVER]],
    "lower_beam": [[0.0, H1 - D_DECK / 2 - HOOK], [0.0, H1], [SPAN, H1], [SPAN, H1 - D_DECK / 2 - HOOK]],
    "upper_beam": [[0.0, H2 - D_DECK / 2 - HOOK], [0.0, H2], [SPAN, H2], [SPAN, H2 - D_DECK / 2 - HOOK]],
}


def radius(rows: int) -> float:
    return D / (2 * rows)


def deck_strip(rows: int, beam_axis: float) -> list[float]:
    """The rectangle of a deck strip: two lattice rows on the beam's top row, continuing the
    frame's hexagonal lattice (which starts at (−D/2 + r, r), rows √3 r apart, odd rows shifted
    by r) so that its bottom row links to the beam; it stops a disc short of the columns. Its
    rectangle starts r below its first row, up to (√3 − 1) r into the beam's top cover."""
    r = radius(rows)
    pitch = math.sqrt(3) * r
    top_row = math.floor((beam_axis + D_DECK / 2 - 2 * r) / pitch + 1e-9)  # the beam's top row index
    row = top_row + 1
    z0 = row * pitch  # its first row's centres at z0 + r, on lattice row `row`
    x0 = -D / 2 + (row % 2) * r + 2 * r * math.ceil((D + r - (row % 2) * r) / (2 * r))
    return [x0, z0, SPAN - D / 2 - r, z0 + 2 * r + pitch]


def case(rows: int, pga: float, start: float, duration: float, gravity_time: float, safety: float = 0.5) -> str:
    """The bent under gravity, then shaken by the record window [start, start + duration] s
    scaled to `pga` (m/s²), which starts at model time `gravity_time`."""
    motion = f'motion = {{ fema_p695 = {RSN}, component = "{COMPONENT}", start = {start}, duration = {duration}, pga = {pga}, delay = {gravity_time} }}\n'
    bcs = "".join(_bc(g, "fixed", 'dofs = ["z", "rot"]\n') + _bc(g, "acceleration", f'dofs = ["x"]\n{motion}') for g in SUPPORTS)
    shake = f'name = "shake"\nduration = {duration + gravity_time}\nmass_damping = {DAMPING}\ndamping_relative_to = "base"\n'
    return _case(rows, f"RSN {RSN}{COMPONENT} at PGA {pga} m/s2", bcs, gravity_time, shake, safety)


def pushover_case(rows: int, push: float) -> str:
    """The bent under gravity, then its lower level (beam and joints) driven in x at PUSH_SPEED
    to `push` (m), eased in over PUSH_RAMP, with local damping: the lower-storey sway."""
    ramp = f"{{ time = [0, {GRAVITY_TIME}, {GRAVITY_TIME + PUSH_RAMP}], value = [0, 0, {PUSH_SPEED}] }}"
    bcs = "".join(_bc(g, "fixed") for g in SUPPORTS) + _bc("lower_level", "velocity", f'dofs = ["x"]\ntable = {ramp}\n')
    push_stage = f'name = "push"\nduration = {GRAVITY_TIME + PUSH_RAMP / 2 + push / PUSH_SPEED}\nlocal_damping = 0.3\n'
    return _case(rows, "pushover", bcs, GRAVITY_TIME, push_stage, 0.5)


def _case(rows: int, title: str, bcs: str, gravity_time: float, stage: str, safety: float) -> str:
    if (SPAN / (2 * radius(rows))) % 1:
        raise ValueError(f"rows = {rows}: the span (9 m) must be a whole number of element diameters (rows a multiple of 4)")
    r = radius(rows)
    strips = {name: deck_strip(rows, axis) for name, axis in (("lower_deck", H1), ("upper_deck", H2))}
    # A region's cells fill its outline, so a strip's mass is ρ × its rectangle × the depth.
    deck_rho = {name: DECK_MASS / ((b[2] - b[0]) * (b[3] - b[1]) * D) for name, b in strips.items()}
    bars = "".join(_bars(name, axis) for name, axis in BAR_AXES.items())
    decks = "".join(
        f'[[material]]\nname = "{name}"\nE = {DECK_E}\nnu = {NU}\nrho = {deck_rho[name]:.1f}\nfriction_angle = 35\n'
        # Strengths far above its stresses: the strip is a mass carrier and stays whole.
        f'cohesion = 1e8\ntensile_strength = 1e8\n[[region]]\nname = "{name}"\nmaterial = "{name}"\npacking = "hexagonal"\n'
        f"radius = {r}\nrectangle = {strips[name]}\n"
        for name in strips
    )

    def band(name: str, z0: float, z1: float) -> str:  # the frame's elements between two heights
        return f'[[group]]\nname = "{name}"\nregion = "frame"\nbox = [-1, {z0}, {SPAN + 1}, {z1}]\n'

    groups = (
        band("lower_storey", 1.01 * r, H1 - D_DECK / 2)
        + band("lower_level", H1 - D_DECK / 2, H1 + D_DECK / 2)
        + band("upper_storey", H1 + D_DECK / 2, H2 - D_DECK / 2)
        + band("upper_level", H2 - D_DECK / 2, TOP)
    )
    sensors = "".join(f'[[sensor]]\nname = "{g}"\ngroup = "{g}"\n' for g in SENSORS)
    return f"""
title = "double-deck viaduct bent: {title}"
[model]
plane = "stress"
depth = {D}
gravity = [0, -{G}]
[[material]]
name = "concrete"
E = {E}
nu = {NU}
rho = {RHO}
friction_angle = 35
cohesion = {COHESION}
tensile_strength = {F_T}
compressive_strength = {F_C}
[[region]]
name = "frame"
material = "concrete"
packing = "hexagonal"
radius = {r}
polygon = {OUTLINE}
holes = [{WINDOW}]
{decks}{bars}[laws.bars]
yield_stress = {F_Y}
hardening = {HARDENING}
rupture_strain = 0.1
density = {BAR_RHO}
[[group]]
name = "base"
region = "frame"
box = [-1, -1, {SPAN + 1}, {1.01 * r}]
{groups}[[wall]]
name = "ground"
from = [-20, -0.07]
to = [{SPAN + 20}, -0.07]
material = "concrete"
[links]
gap_tolerance = 0.01
[laws.element_springs]
linked_pairs = "skip"
[laws.elastic_wave]
breakage = "softening"
fracture_energy = 100
{bcs}{sensors}[time]
safety = {safety}
[[stage]]
name = "gravity"
duration = {gravity_time}
local_damping = 0.7
until_unbalanced = 1e-3
[[stage]]
{stage}[output]
frame_interval = 0.1
history_interval = 0.005
"""


def _bars(name: str, axis: list) -> str:
    return f"""[[bars]]
name = "{name}"
region = "frame"
axis = {axis}
depth = {D}
cover = {COVER}
longitudinal = {{ area = {BAR_AREA}, diameter = 0.025 }}
transverse = {{ area = 2.26e-4, diameter = 0.012, spacing = {TIE_SPACING} }}
"""


def _bc(group: str, kind: str, extra: str = "") -> str:
    return f'[[bc]]\ngroup = "{group}"\nkind = "{kind}"\n{extra}'


def capacity(sim: exdem.Simulation, rows: int) -> dict:
    """The lower-storey sway mechanism: hinges at both column bases and under the lower beam, the
    part above translating without rotation, V = Σ M_n(N)/h over the four hinges with each
    column's gravity load N at the hinge (the weight above it, half to each column) and h from
    the held row's centres to the beam's soffit; M_n from the fibre section with the model's
    laws (exdem.rc_section)."""
    z = sim.reference[:, 1]
    weight = sim.mass.sum() * G
    soffit = H1 - D_DECK / 2
    hinges = []
    for at in (radius(rows), soffit):
        axial = sim.mass[z > at].sum() * G / 2
        section = exdem.rc_section(rows, axial, width=D, depth=D, cover=COVER, bar_area=BAR_AREA, compressive_strength=F_C, tensile_strength=F_T, yield_stress=F_Y, hardening=HARDENING)
        hinges.append({"z_m": at, "axial_N": axial, "nominal_moment_Nm": section["nominal_moment"], "yield_moment_Nm": section["yield_moment"]})
    h = soffit - radius(rows)
    shear = 2 * sum(p["nominal_moment_Nm"] for p in hinges) / h
    return {"mechanism": "lower-storey sway, 4 hinges", "clear_height_m": h, "hinges": hinges, "base_shear_N": shear, "weight_N": weight, "base_shear_over_weight": shear / weight}


def base_shear(sim: exdem.Simulation, sensors: dict) -> np.ndarray:
    """The x force of the bent on its supports from the sensors: minus the inertia forces of the
    free parts (group mass × the group's mean acceleration) and the mass damping, which acts on
    the velocity relative to the base. An estimate: a group's mean is over its elements, not
    weighted by their masses (equal in the frame and the strips, not among bar nodes)."""
    base = sensors["base"]
    total = np.zeros_like(base["time"])
    for name, s in sensors.items():
        if name != "base":
            m = sim.mass[sim.groups[name]].sum()
            total -= m * (s["ax"] + DAMPING * (s["vx"] - base["vx"]))
    return total


def pushover(rows: int, push: float, out: Path, samples: int = 300) -> dict:
    """Drive the lower level to `push` (m) after gravity; sample its mean x displacement and the
    base shear (the x force of the bent on the held supports, as exdem.portal_frame.pushover),
    plot them against the sway mechanism and return the peak."""
    sim = exdem.Simulation(pushover_case(rows, push))
    cap = capacity(sim, rows)
    held = np.concatenate([sim.groups[g] for g in SUPPORTS])
    level = sim.groups["lower_level"]
    wall = time.perf_counter()
    sim.run_stage("gravity")
    start = sim.displacement[level, 0].mean()
    steps = sim.use_stage("push")
    chunk = max(steps // samples, 1)
    drift, shear = [], []
    for _ in range(0, steps, chunk):
        sim.step(chunk)
        drift.append((sim.displacement[level, 0].mean() - start) / H1)
        shear.append(sim.force[held, 0].sum())
    drift, shear = np.array(drift), np.array(shear)
    k = int(np.argmax(shear))
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.plot(drift * 100, shear / 1e3, label=f"model, {rows} rows")
    ax.axhline(cap["base_shear_N"] / 1e3, color="k", ls=":", label="sway mechanism Σ M_n / h")
    ax.set_xlabel("lower-storey drift (%)")
    ax.set_ylabel("base shear (kN)")
    ax.legend()
    fig.savefig(out / "pushover.png", dpi=90)
    plt.close(fig)
    result = {"rows": rows, "elements": sim.n, "steps": steps, "dt_s": sim.dt, "push_m": push, "capacity": cap, "peak_base_shear_N": float(shear[k]), "drift_at_peak": float(drift[k]), "peak_over_mechanism": float(shear[k] / cap["base_shear_N"]), "base_shear_at_end_N": float(shear[-1]), "wall_s": time.perf_counter() - wall}
    (out / "pushover.json").write_text(json.dumps(result, indent=2))
    return result


def animate(run_dir: Path, start: float, path: Path, broken) -> None:
    frames = [(t, x, f) for t, x, f in exdem.post.read_frames(run_dir, ("radius", "region")) if t >= start - 1e-9]
    # Region codes: the frame 0, the deck strips 1 and 2, the bars after them.
    colours = np.array([[0.5, 0.5, 0.5], [0.72, 0.55, 0.3], [0.72, 0.55, 0.3], [0.6, 0.05, 0.05]])
    fig, ax = plt.subplots(figsize=(5.2, 5.6), constrained_layout=True)

    def draw(k):
        t, p, f = frames[k]
        ax.clear()
        discs = [Circle(c, rad) for c, rad in zip(p, f["radius"])]
        ax.add_collection(PatchCollection(discs, facecolor=colours[np.minimum(f["region"].astype(int), 3)], edgecolor="none"))
        ax.axhline(-0.07, color="k", lw=1)
        ax.set_xlim(-6, SPAN + 6)
        ax.set_ylim(-0.5, TOP + 1.5)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t - start:5.2f} s of the record, {int(broken(t))} broken links", fontsize=10)

    FuncAnimation(fig, draw, frames=len(frames)).save(path, writer=PillowWriter(fps=8), dpi=60)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default="results/double_deck_viaduct")
    parser.add_argument("--rows", type=int, default=4, help="elements across a column (a multiple of 4)")
    parser.add_argument("--pga", type=float, default=PGA, help="target PGA of the record (m/s²); default 0.5 g, the record's own is 5.0 (0.51 g)")
    parser.add_argument("--start", type=float, default=4.5, help="start of the record window (s)")
    parser.add_argument("--duration", type=float, default=5.0, help="length of the record window (s)")
    parser.add_argument("--safety", type=float, default=0.5, help="time step as a fraction of the critical step")
    parser.add_argument("--pushover", type=float, metavar="PUSH", help="instead: push the lower level to PUSH (m) and write pushover.png, pushover.json")
    args = parser.parse_args()
    if args.rows < 4 or args.rows % 4:
        parser.error(f"--rows {args.rows}: must be a multiple of 4 (the 9 m span a whole number of element diameters)")
    out = Path(args.out)
    run_dir = out / "run"
    out.mkdir(parents=True, exist_ok=True)
    if args.pushover:
        print(json.dumps(pushover(args.rows, args.pushover, out), indent=2))
        return

    wall = time.perf_counter()
    text = case(args.rows, args.pga, args.start, args.duration, GRAVITY_TIME, args.safety)
    try:
        exdem.run(text, run_dir, progress=False)
    except exdem.UnstableError as error:
        # The histories up to the failure are on disk: report them, with the engine's message.
        print(f"the run stopped: {error}")
    report(args, text, out, time.perf_counter() - wall, wall)


def report(args, text: str, out: Path, engine_wall: float, wall: float) -> None:
    """The figures and viaduct.json of a run (completed or stopped) in out/run."""
    run_dir = out / "run"
    summary = json.loads((run_dir / "summary.json").read_text())
    sim = exdem.Simulation(text)  # masses and groups for the capacity and the base shear
    cap = capacity(sim, args.rows)
    energy = np.genfromtxt(run_dir / "energy.csv", delimiter=",", names=True)
    sensors = {n: exdem.post.read_sensor(run_dir / f"sensor_{n}.csv") for n in SENSORS}
    shake = energy["stage"] == 1  # stages are numbered in energy.csv: gravity 0, shake 1
    t0 = GRAVITY_TIME  # the record's delay: the model stands still under gravity until then
    t = sensors["base"]["time"]
    keep = t >= t0 - 1e-9
    # Displacements relative to the state at the record's start (the deck sag is not drift).
    u = {n: {c: s[c] - np.interp(t0, s["time"], s[c]) for c in ("ux", "uz")} for n, s in sensors.items()}
    drift1 = (u["lower_level"]["ux"] - u["base"]["ux"]) / H1
    drift2 = (u["upper_level"]["ux"] - u["lower_level"]["ux"]) / (H2 - H1)
    sag = u["upper_deck"]["uz"]
    # The upper deck has collapsed when its mean height has dropped by half a storey.
    fallen = np.nonzero(keep & (sag < -(H2 - H1) / 2))[0]
    collapse_time = float(t[fallen[0]] - t0) if len(fallen) else None
    shear = base_shear(sim, sensors)

    te = energy["time"]
    total = energy["broken_tension"] + energy["broken_shear"]
    # Damage onset: a tenth of the links broken; the drifts after it include the fall itself.
    damaged = np.nonzero((te >= t0) & (total >= 0.1 * summary["links"]))[0]
    onset = float(te[damaged[0]] - t0) if len(damaged) else None

    def window(until):
        return keep if until is None else keep & (t - t0 <= until)

    def peak(d, until):
        return float(np.abs(d[window(until)]).max())

    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
    ax[0].plot(t[keep] - t0, drift1[keep] * 100, label="lower storey (0–6 m)")
    ax[0].plot(t[keep] - t0, drift2[keep] * 100, label="upper storey (6–12 m)")
    ax[0].set_ylabel("drift ratio (%)")
    ax[0].set_ylim(-4, 4)  # beyond a few per cent it is the fall, not drift
    ax[0].legend()
    ax[1].plot(t[keep] - t0, shear[keep] / cap["weight_N"], lw=0.8, label="base shear (inertia of the sensor groups)")
    for sign in (1, -1):
        ax[1].axhline(sign * cap["base_shear_over_weight"], color="k", ls=":", lw=0.8, label="sway mechanism Σ M_n / h" if sign == 1 else None)
    ax[1].set_ylabel("base shear / weight")
    ax[1].legend(fontsize=8)
    ax[2].plot(t[keep] - t0, u["lower_deck"]["uz"][keep], label="lower deck")
    ax[2].plot(t[keep] - t0, sag[keep], label="upper deck")
    ax[2].axhline(-(H2 - H1) / 2, color="k", ls=":", lw=0.8, label="collapse criterion")
    if collapse_time is not None:
        for a in ax:
            a.axvline(collapse_time, color="r", lw=0.8)
    ax[2].set_ylabel("mean vertical displacement (m)")
    ax[2].set_xlabel("time after the record starts (s)")
    ax[2].legend()
    fig.savefig(out / "drift.png", dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
    ax.plot(te[shake] - t0, energy["broken_tension"][shake], label="tension")
    ax.plot(te[shake] - t0, energy["broken_shear"][shake], label="shear")
    ax.plot(te[shake] - t0, total[shake], "k", label="total")
    if collapse_time is not None:
        ax.axvline(collapse_time, color="r", lw=0.8)
    ax.set_xlabel("time after the record starts (s)")
    ax.set_ylabel("broken links (cumulative)")
    ax.legend()
    fig.savefig(out / "cracks.png", dpi=90)
    plt.close(fig)

    animate(run_dir, t0, out / "collapse.gif", lambda tt: np.interp(tt, te, total))
    record = exdem.motion.fema_p695(RSN, COMPONENT)
    result = {
        "record": f"RSN {RSN} component {COMPONENT}: {record.metadata.get('event', '')} {record.metadata.get('station', '')}".strip(),
        "record_window_s": [args.start, args.start + args.duration],
        "pga_m_per_s2": args.pga,
        "pga_g": args.pga / 9.80665,
        "rows": args.rows,
        "status": summary["status"],
        "message": summary.get("message"),
        "model_time_reached_s": summary.get("time"),
        "elements": summary.get("elements"),
        "links": summary.get("links"),
        "dt_s": summary.get("dt"),
        "steps": summary.get("steps"),
        "unbalanced_ratio_after_gravity": summary["stages"][0].get("unbalanced_ratio"),
        "capacity": cap,
        "peak_base_shear_N": peak(shear, collapse_time),
        "peak_base_shear_over_weight": peak(shear, collapse_time) / cap["weight_N"],
        "peak_base_shear_before_onset_N": peak(shear, onset),
        "collapse_time_s": collapse_time,
        "collapse_criterion": "upper deck mean vertical displacement below -3 m (half a storey), relative to the record start",
        "damage_onset_s": onset,
        "damage_onset_criterion": "10 % of the links broken",
        "peak_drift_lower_before_onset": peak(drift1, onset),
        "peak_drift_upper_before_onset": peak(drift2, onset),
        "peak_drift_lower_until_collapse": peak(drift1, collapse_time),
        "peak_drift_upper_until_collapse": peak(drift2, collapse_time),
        "broken_tension": int(energy["broken_tension"][-1]),
        "broken_shear": int(energy["broken_shear"][-1]),
        "broken_at_collapse": None if collapse_time is None else int(np.interp(collapse_time + t0, te, total)),
        "engine_wall_s": engine_wall,
        "total_wall_s": time.perf_counter() - wall,
    }
    (out / "viaduct.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))
    print(f"wrote {out / 'collapse.gif'}, {out / 'drift.png'}, {out / 'cracks.png'}, {out / 'viaduct.json'}; engine output in {run_dir}")


if __name__ == "__main__":
    main()
