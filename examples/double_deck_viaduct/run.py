"""Collapse of a two-level reinforced-concrete frame bent of a double-deck viaduct under a strong
recorded ground motion (the application of Meguro & Hakuno's extended DEM: collapse simulation of
a double-deck bridge). Columns 9 m apart, lower deck beam at 6 m, upper deck beam at 12 m,
members 0.8 m deep, on a rigid base shaken in x by a FEMA P695 far-field record.

    python examples/double_deck_viaduct/run.py --out results/double_deck_viaduct [--pga 12]

Writes collapse.gif, drift.png, cracks.png and viaduct.json into --out.
"""

import argparse
import json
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
RSN, COMPONENT = 1111, "a"  # 1995 Kobe, Nishi-Akashi
GRAVITY_TIME = 0.5  # the record starts then; the gravity stage ends earlier, on the unbalanced-force ratio
GROUND = -0.25  # the ground wall, below the base elements (radius 0.8/(3√3) = 0.154 m at rows = 3)
DECK_RHO = 4800.0  # the deck beams carry the deck's mass: 2 × concrete density (see README)
BAR_AREA = 5.0e-3  # bar area per face in the model depth (m²): 0.8 % of the section per face


def case(rows: int, pga: float, start: float, duration: float, gravity_time: float) -> str:
    column = f"depth = {D}\nrows = {rows}\nbar_area = {BAR_AREA}\n"
    deck = f"depth = {D_DECK}\nrows = {rows}\nbar_area = {BAR_AREA}\n"
    return f"""
title = "double-deck viaduct bent, RSN {RSN}{COMPONENT} at PGA {pga} m/s2"
[model]
plane = "stress"
depth = {D}
gravity = [0, -9.81]
[[material]]
name = "concrete"
E = 2.5e10
nu = 0.2
rho = 2400
friction_angle = 35
cohesion = 5e6
tensile_strength = 2.5e6
[[material]]
name = "deck"
E = 2.5e10
nu = 0.2
rho = {DECK_RHO}
friction_angle = 35
cohesion = 5e6
tensile_strength = 2.5e6
[[member]]
name = "left"
material = "concrete"
points = [[0, 0], [0, {H2 + D_DECK / 2}]]
{column}
[[member]]
name = "right"
material = "concrete"
points = [[{SPAN}, 0], [{SPAN}, {H2 + D_DECK / 2}]]
{column}
[[member]]
name = "lower_deck"
material = "deck"
points = [[0, {H1}], [{SPAN}, {H1}]]
{deck}
[[member]]
name = "upper_deck"
material = "deck"
points = [[0, {H2}], [{SPAN}, {H2}]]
{deck}
[[group]]
name = "base"
box = [-1, -0.01, {SPAN + 1}, 0.01]
[[wall]]
name = "ground"
from = [-20, {GROUND}]
to = [{SPAN + 20}, {GROUND}]
material = "concrete"
[links]
gap_tolerance = 0.5
[laws.element_springs]
[laws.pore_springs]
[laws.reinforcement]
yield_stress = 4e8
hardening = 0.01
rupture_strain = 0.1
[[bc]]
group = "base"
kind = "fixed"
dofs = ["z", "rot"]
[[bc]]
group = "base"
kind = "acceleration"
dofs = ["x"]
motion = {{ fema_p695 = {RSN}, component = "{COMPONENT}", start = {start}, duration = {duration}, pga = {pga}, delay = {gravity_time} }}
[[sensor]]
name = "base"
group = "base"
[[sensor]]
name = "lower"
group = "lower_deck"
[[sensor]]
name = "upper"
group = "upper_deck"
[[stage]]
name = "gravity"
duration = {gravity_time}
local_damping = 0.7
until_unbalanced = 1e-3
[[stage]]
name = "shake"
duration = {duration + gravity_time}
mass_damping = 0.5
[output]
frame_interval = 0.1
history_interval = 0.005
"""


def animate(run_dir: Path, start: float, path: Path, broken) -> None:
    frames = [(t, x, f["radius"]) for t, x, f in exdem.post.read_frames(run_dir) if t >= start - 1e-9]
    fig, ax = plt.subplots(figsize=(5.2, 5.6), constrained_layout=True)

    def draw(k):
        t, p, r = frames[k]
        ax.clear()
        discs = [Circle(c, rad) for c, rad in zip(p, r)]
        ax.add_collection(PatchCollection(discs, facecolor="0.45", edgecolor="none"))
        ax.axhline(GROUND, color="k", lw=1)
        ax.set_xlim(-6, SPAN + 6)
        ax.set_ylim(-0.5, H2 + 2)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t - start:5.2f} s of the record, {int(broken(t))} broken links", fontsize=10)

    FuncAnimation(fig, draw, frames=len(frames)).save(path, writer=PillowWriter(fps=8), dpi=70)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default="results/double_deck_viaduct")
    parser.add_argument("--rows", type=int, default=3)
    parser.add_argument("--pga", type=float, default=5.0, help="target PGA of the record (m/s²); 5.0 is its own, 0.51 g")
    parser.add_argument("--start", type=float, default=4.0, help="start of the record window (s)")
    parser.add_argument("--duration", type=float, default=8.0, help="length of the record window (s)")
    args = parser.parse_args()
    out = Path(args.out)
    run_dir = out / "run"
    out.mkdir(parents=True, exist_ok=True)

    wall = time.perf_counter()
    summary = exdem.run(case(args.rows, args.pga, args.start, args.duration, GRAVITY_TIME), run_dir, progress=False)
    engine_wall = time.perf_counter() - wall

    energy = np.genfromtxt(run_dir / "energy.csv", delimiter=",", names=True)
    sensors = {n: exdem.post.read_sensor(run_dir / f"sensor_{n}.csv") for n in ("base", "lower", "upper")}
    shake = energy["stage"] == 1  # stages are numbered in energy.csv: gravity 0, shake 1
    gravity_end = float(energy["time"][shake][0])
    t0 = GRAVITY_TIME  # the record's delay: the model stands still under gravity until then
    base, lower, upper = (sensors[n] for n in ("base", "lower", "upper"))
    t = upper["time"]
    keep = t >= t0 - 1e-9
    # Drift relative to the state at the end of gravity (the deck sag is not drift).
    ux = {n: s["ux"] - np.interp(t0, s["time"], s["ux"]) for n, s in sensors.items()}
    drift1 = (ux["lower"] - ux["base"]) / H1
    drift2 = (ux["upper"] - ux["lower"]) / (H2 - H1)
    sag = upper["uz"] - np.interp(t0, t, upper["uz"])
    # The upper deck has collapsed when its mean height has dropped by half a storey.
    fallen = np.nonzero(keep & (sag < -(H2 - H1) / 2))[0]
    collapse_time = float(t[fallen[0]] - t0) if len(fallen) else None
    lower_sag = lower["uz"] - np.interp(t0, t, lower["uz"])

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    ax[0].plot(t[keep] - t0, drift1[keep] * 100, label="lower storey (0–6 m)")
    ax[0].plot(t[keep] - t0, drift2[keep] * 100, label="upper storey (6–12 m)")
    ax[0].set_ylabel("drift ratio (%)")
    ax[0].legend()
    ax[1].plot(t[keep] - t0, lower_sag[keep], label="lower deck")
    ax[1].plot(t[keep] - t0, sag[keep], label="upper deck")
    ax[1].axhline(-(H2 - H1) / 2, color="k", ls=":", lw=0.8, label="collapse criterion")
    if collapse_time is not None:
        for a in ax:
            a.axvline(collapse_time, color="r", lw=0.8)
    ax[1].set_ylabel("mean vertical displacement (m)")
    ax[1].set_xlabel("time after the record starts (s)")
    ax[1].legend()
    fig.savefig(out / "drift.png", dpi=100)
    plt.close(fig)

    te = energy["time"]
    fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
    ax.plot(te[shake] - t0, energy["broken_tension"][shake], label="tension")
    ax.plot(te[shake] - t0, energy["broken_shear"][shake], label="shear")
    ax.plot(te[shake] - t0, energy["broken_tension"][shake] + energy["broken_shear"][shake], "k", label="total")
    if collapse_time is not None:
        ax.axvline(collapse_time, color="r", lw=0.8)
    ax.set_xlabel("time after the record starts (s)")
    ax.set_ylabel("broken links (cumulative)")
    ax.legend()
    fig.savefig(out / "cracks.png", dpi=100)
    plt.close(fig)

    total = energy["broken_tension"] + energy["broken_shear"]
    animate(run_dir, t0, out / "collapse.gif", lambda tt: np.interp(tt, te, total))
    record = exdem.motion.fema_p695(RSN, COMPONENT)

    # Damage onset: a tenth of the links broken; the drifts after it include the fall itself.
    damaged = np.nonzero((te >= t0) & (total >= 0.1 * summary["links"]))[0]
    onset = float(te[damaged[0]] - t0) if len(damaged) else None

    def peak(d, until):
        window = keep if until is None else keep & (t - t0 <= until)
        return float(np.abs(d[window]).max())

    result = {
        "record": f"RSN {RSN} component {COMPONENT}: {record.metadata.get('event', '')} {record.metadata.get('station', '')}".strip(),
        "record_window_s": [args.start, args.start + args.duration],
        "pga_m_per_s2": args.pga,
        "rows": args.rows,
        "elements": summary.get("elements"),
        "links": summary.get("links"),
        "dt_s": summary.get("dt"),
        "gravity_stage_s": gravity_end,
        "unbalanced_ratio_after_gravity": summary["stages"][0].get("unbalanced_ratio"),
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
