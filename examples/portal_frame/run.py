"""One-bay reinforced-concrete portal frame (columns 4 m, beam 6 m, members 0.5 m square) of
pore-spring members with reinforcement links:

1. first period from free vibration, against an elastic frame calculation;
2. pushover to collapse (displacement-controlled push at beam level), base shear vs drift;
3. collapse under strong sinusoidal base shaking, as an animation (GIF).

    python examples/portal_frame/run.py --out results/portal_frame [--rows 6] [--quick]
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import PillowWriter  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

import exdem  # noqa: E402

H, L, D = 4.0, 6.0, 0.5  # column height to the beam axis, span, member depth and width (m)
E, NU, RHO = 2.5e10, 0.2, 2400.0


def case(rows: int, loading: str, duration: float) -> str:
    """The frame as a case file; `loading` is "free", "push" or "shake"."""
    bcs = {
        "free": '[[bc]]\ngroup = "left.start"\nkind = "fixed"\n[[bc]]\ngroup = "right.start"\nkind = "fixed"\n',
        "push": '[[bc]]\ngroup = "left.start"\nkind = "fixed"\n[[bc]]\ngroup = "right.start"\nkind = "fixed"\n'
        '[[bc]]\ngroup = "pushed"\nkind = "velocity"\ndofs = ["x"]\ntable = { time = [0, 0.3], value = [0, 0.1] }\n',
        "shake": '[[bc]]\ngroup = "base"\nkind = "fixed"\ndofs = ["z", "rot"]\n'
        '[[bc]]\ngroup = "base"\nkind = "acceleration"\ndofs = ["x"]\nsine = { amplitude = 12.0, frequency = 2.0 }\n',
    }[loading]
    gravity = "[0, 0]" if loading == "free" else "[0, -9.81]"
    damping = {"free": "", "push": "local_damping = 0.3", "shake": "mass_damping = 0.5"}[loading]
    return f"""
title = "portal frame: {loading}"
[model]
plane = "stress"
depth = {D}
gravity = {gravity}
[[material]]
name = "concrete"
E = {E}
nu = {NU}
rho = {RHO}
friction_angle = 35
cohesion = 6e6
tensile_strength = 3e6
[[member]]
name = "left"
material = "concrete"
points = [[0, 0], [0, {H + D / 2}]]
depth = {D}
rows = {rows}
bar_area = 1.25e-3
[[member]]
name = "right"
material = "concrete"
points = [[{L}, 0], [{L}, {H + D / 2}]]
depth = {D}
rows = {rows}
bar_area = 1.25e-3
[[member]]
name = "beam"
material = "concrete"
points = [[0, {H}], [{L}, {H}]]
depth = {D}
rows = {rows}
bar_area = 1.25e-3
[[group]]
name = "base"
box = [-1, -0.01, {L + 1}, 0.01]
[[group]]
name = "pushed"
box = [{-D / 2}, {H - D / 2}, {D / 2}, {H + D / 2}]
[[wall]]
name = "ground"
from = [-8, -0.07]
to = [{L + 8}, -0.07]
material = "concrete"
[links]
gap_tolerance = 0.5
[laws.element_springs]
[laws.pore_springs]
[laws.reinforcement]
yield_stress = 4e8
hardening = 0.01
rupture_strain = 0.1
{bcs}
[[stage]]
name = "{loading}"
duration = {duration}
{damping}
[output]
vtk = false
"""


def elastic_period(height: float, span: float) -> dict:
    """Sway period of a fixed-base portal with a flexible beam (lateral stiffness as in Chopra,
    Dynamics of Structures, §1.3): k = 24 E I_c/h³ · (12ρ + 1)/(12ρ + 4), ρ = (I_b/L)/(4 I_c/h);
    mass: beam + 13/35 of each column (the cubic sway shape). Called with the centreline lengths
    (H, L) and with the clear lengths (H − D/2, L − D) of a frame with rigid joint zones."""
    i = D * D**3 / 12.0
    rho = (i / span) / (4.0 * i / height)
    k = 24.0 * E * i / height**3 * (12.0 * rho + 1.0) / (12.0 * rho + 4.0)
    m_beam, m_col = RHO * D * D * L, RHO * D * D * H
    m = m_beam + 2.0 * 13.0 / 35.0 * m_col
    return {"stiffness_N_per_m": k, "mass_kg": m, "period_s": 2.0 * np.pi * np.sqrt(m / k)}


def free_vibration(rows: int) -> dict:
    sim = exdem.Simulation(case(rows, "free", 1.0))
    beam = sim.groups["beam"]
    v = sim.velocity
    v[beam, 0] = 0.02
    sim.velocity = v
    steps = sim.use_stage("free")
    chunk = max(steps // 2000, 1)
    t, u = [], []
    for _ in range(0, steps, chunk):
        sim.step(chunk)
        t.append(sim.time)
        u.append(sim.displacement[beam, 0].mean())
    t, u = np.array(t), np.array(u) - np.mean(u)
    # Period from the upward zero crossings (linear interpolation between samples).
    up = np.nonzero((u[:-1] < 0) & (u[1:] >= 0))[0]
    crossings = t[up] - u[up] * (t[up + 1] - t[up]) / (u[up + 1] - u[up])
    return {"period_s": float(np.mean(np.diff(crossings))), "time": t, "drift": u}


def pushover(rows: int, duration: float) -> dict:
    sim = exdem.Simulation(case(rows, "push", duration))
    g = sim.groups
    bases = np.concatenate([g["left.start"], g["right.start"]])
    steps = sim.use_stage("push")
    chunk = max(steps // 400, 1)
    drift, shear, frames = [], [], []
    for k in range(0, steps, chunk):
        sim.step(chunk)
        drift.append(sim.displacement[g["pushed"], 0].mean())
        # The fixed base elements feel the base shear as the interaction force the frame exerts.
        shear.append(sim.force[bases, 0].sum())
    return {"drift": np.array(drift), "base_shear": np.array(shear), "final": sim.position, "radius": sim.radius}


def draw_state(ax, position, radius, title):
    ax.clear()
    ax.add_collection(PatchCollection([Circle(p, r) for p, r in zip(position, radius)], facecolor="0.6", edgecolor="none"))
    ax.axhline(-0.07, color="k", lw=1)
    ax.set_xlim(-4, L + 4)
    ax.set_ylim(-0.5, H + 2)
    ax.set_aspect("equal")
    ax.set_title(title)


def shaking(rows: int, duration: float, out: Path) -> dict:
    sim = exdem.Simulation(case(rows, "shake", duration))
    steps = sim.use_stage("shake")
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    writer = PillowWriter(fps=15)
    frames = 60
    chunk = max(steps // frames, 1)
    with writer.saving(fig, out / "collapse.gif", dpi=80):
        for _ in range(frames):
            sim.step(chunk)
            draw_state(ax, sim.position, sim.radius, f"base 12 m/s² at 2 Hz, t = {sim.time:.2f} s")
            writer.grab_frame()
    plt.close(fig)
    top = sim.position[sim.groups["beam"], 1].mean()
    return {"beam_level_final_m": float(top)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default="results/portal_frame")
    parser.add_argument("--rows", type=int, default=6)
    parser.add_argument("--quick", action="store_true", help="short pushover and shaking (a smoke test)")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    push_time, shake_time = (0.3, 0.3) if args.quick else (5.0, 4.0)

    reference = elastic_period(H, L)
    clear = elastic_period(H - D / 2, L - D)
    free = free_vibration(args.rows)
    push = pushover(args.rows, push_time)
    shake = shaking(args.rows, shake_time, out)

    fig, ax = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    ax[0].plot(free["time"], free["drift"] * 1e3)
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("beam sway (mm)")
    ax[0].set_title(f"T1 = {free['period_s']:.4f} s; elastic frame {reference['period_s']:.4f} s (centreline), {clear['period_s']:.4f} s (clear spans)", fontsize=9)
    # The base shear rings with the frame's own vibration as links break: show a running mean too.
    window = 9
    smooth = np.convolve(push["base_shear"], np.ones(window) / window, mode="same")
    ax[1].plot(push["drift"] * 100 / H, push["base_shear"] / 1e3, color="0.75", lw=0.8, label="sampled")
    ax[1].plot(push["drift"] * 100 / H, smooth / 1e3, lw=1.5, label=f"running mean of {window}")
    ax[1].legend()
    ax[1].set_xlabel("drift (% of column height)")
    ax[1].set_ylabel("base shear (kN)")
    ax[1].set_title("pushover at the left beam-column joint (0.1 m/s after a 0.3 s ramp)")
    fig.savefig(out / "period_and_pushover.png", dpi=110)
    fig2, ax2 = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    draw_state(ax2, push["final"], push["radius"], "end of pushover")
    fig2.savefig(out / "pushover_final.png", dpi=110)

    summary = {
        "rows": args.rows,
        "period_s": free["period_s"],
        "elastic_frame_period_s": reference["period_s"],
        "period_error": free["period_s"] / reference["period_s"] - 1.0,
        "elastic_frame_period_clear_spans_s": clear["period_s"],
        "period_error_clear_spans": free["period_s"] / clear["period_s"] - 1.0,
        "peak_base_shear_kN": float(push["base_shear"].max() / 1e3),
        "final_drift_m": float(push["drift"][-1]),
        **shake,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
