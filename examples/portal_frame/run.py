"""One-bay reinforced-concrete portal frame (columns 4 m, beam 6 m, members 0.5 m square): one
hexagonal region of elastic-wave concrete (tension softening, crushing) with embedded bars:

1. first period from free vibration, against an elastic frame calculation;
2. pushover to 2 % drift (displacement-controlled push at beam level), base shear vs drift,
   against the sway mechanism of the columns' nominal moments;
3. the frame under strong sinusoidal base shaking, as an animation (GIF).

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
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

import exdem  # noqa: E402

H, L, D = 4.0, 6.0, 0.5  # column height to the beam axis, span, member depth and width (m)
E, NU, RHO = 2.5e10, 0.2, 2400.0
COVER = 0.05  # face to the centre of the longitudinal bars (m)
# Nominal moment of a member section (0.5 × 0.5 m, 1.25e-3 m² per face at 50 mm cover, N = 0):
# the fibre analysis of crates/exdem-core/src/verify/rc.rs. The columns' gravity load (~30 kN)
# barely changes it.
M_N = 244.6e3
PUSH_START, PUSH_RAMP, PUSH_SPEED = 0.1, 0.1, 0.08  # s, s, m/s: gravity settles, then the push
PUSH = 0.08  # the full push (m): 2 % drift
SHAKE = {"amplitude": 12.0, "frequency": 2.0}  # base acceleration (m/s², Hz)

# The frame outline, an inverted U: columns to the top of the beam, the beam between them.
OUTLINE = [
    [-D / 2, 0], [D / 2, 0], [D / 2, H - D / 2], [L - D / 2, H - D / 2], [L - D / 2, 0],
    [L + D / 2, 0], [L + D / 2, H + D / 2], [-D / 2, H + D / 2],
]  # fmt: skip


def bars(name: str, axis: list) -> str:
    return f"""[[bars]]
name = "{name}"
region = "frame"
axis = {axis}
depth = {D}
cover = {COVER}
longitudinal = {{ area = 1.25e-3, diameter = 0.02 }}
transverse = {{ area = 1.57e-4, diameter = 0.01, spacing = 0.1 }}
"""


def bc(group: str, kind: str, extra: str = "") -> str:
    return f'[[bc]]\ngroup = "{group}"\nkind = "{kind}"\n{extra}'


def case(rows: int, loading: str, duration: float) -> str:
    """The frame as a case file, `rows` elements across a member; `loading` is "free", "push"
    or "shake"."""
    r = D / (2 * rows)
    # The base: the concrete's bottom row (centres at z = r) and the column bars' anchors.
    supports = ("base", "left.start", "right.start")
    if loading == "shake":
        sine = "sine = {{ amplitude = {amplitude}, frequency = {frequency} }}\n".format(**SHAKE)
        bcs = "".join(bc(g, "fixed", 'dofs = ["z", "rot"]\n') + bc(g, "acceleration", f'dofs = ["x"]\n{sine}') for g in supports)
    else:
        bcs = "".join(bc(g, "fixed") for g in supports)
    if loading == "push":
        ramp = f"{{ time = [0, {PUSH_START}, {PUSH_START + PUSH_RAMP}], value = [0, 0, {PUSH_SPEED}] }}"
        bcs += bc("pushed", "velocity", f'dofs = ["x"]\ntable = {ramp}\n')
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
compressive_strength = 30e6
[[region]]
name = "frame"
material = "concrete"
packing = "hexagonal"
radius = {r}
polygon = {OUTLINE}
{bars("left", [[0, 0], [0, H + D / 2 - COVER]])}
{bars("right", [[L, 0], [L, H + D / 2 - COVER]])}
{bars("beam", [[-D / 2 + COVER, H], [L + D / 2 - COVER, H]])}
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
[laws.bars]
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


def free_vibration(rows: int, duration: float) -> dict:
    sim = exdem.Simulation(case(rows, "free", duration))
    beam = sim.groups["beam_level"]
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


def longitudinal(sim) -> np.ndarray:
    """The bar segments that run along their member (the rest are stirrup legs)."""
    seg = sim.bars["segments"]
    d = np.abs(sim.reference[seg[:, 1]] - sim.reference[seg[:, 0]])
    along_x = np.isin(seg[:, 0], sim.groups["beam"])
    return np.where(along_x, d[:, 0] > d[:, 1], d[:, 1] > d[:, 0])


def pushover(rows: int, duration: float) -> dict:
    sim = exdem.Simulation(case(rows, "push", duration))
    g = sim.groups
    supports = np.concatenate([g["base"], g["left.start"], g["right.start"]])
    main_bars = longitudinal(sim)
    steps = sim.use_stage("push")
    chunk = max(steps // 400, 1)
    drift, shear, first_yield = [], [], None
    for _ in range(0, steps, chunk):
        sim.step(chunk)
        drift.append(sim.displacement[g["pushed"], 0].mean())
        # The held base elements and bar anchors feel the base shear as the interaction force
        # the frame exerts on them: it drags them along the push.
        shear.append(sim.force[supports, 0].sum())
        yielded = np.nonzero(main_bars & (sim.bars["state"] > 0))[0]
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
        "final": snapshot(sim, 10),
    }


def snapshot(sim, magnify: float) -> dict:
    """What draw_state draws: the elements displaced relative to the base (magnified) and the
    broken links (cracks)."""
    u = sim.displacement
    u[:, 0] -= u[sim.groups["base"], 0].mean()
    position = sim.reference + magnify * u
    return {"position": position, "radius": sim.radius, "concrete": sim.groups["frame"], "cracks": position[sim.links[sim.link_state == 2]], "magnify": magnify}


def draw_state(ax, snap, title):
    ax.clear()
    p, r, concrete = snap["position"], snap["radius"], snap["concrete"]
    steel = np.setdiff1d(np.arange(len(r)), concrete)
    ax.add_collection(PatchCollection([Circle(p[i], r[i]) for i in concrete], facecolor="0.7", edgecolor="none"))
    ax.plot(p[steel, 0], p[steel, 1], ",", color="0.3")
    ax.add_collection(LineCollection(snap["cracks"], colors="firebrick", lw=1.2))
    ax.axhline(-0.07, color="k", lw=1)
    ax.set_xlim(-1.5, L + 1.5)
    ax.set_ylim(-0.3, H + 1)
    ax.set_aspect("equal")
    ax.set_title(f"{title}; displacements × {snap['magnify']:g}, cracks red", fontsize=9)


def shaking(rows: int, duration: float, out: Path) -> dict:
    sim = exdem.Simulation(case(rows, "shake", duration))
    steps = sim.use_stage("shake")
    beam, base = sim.groups["beam_level"], sim.groups["base"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    writer = PillowWriter(fps=15)
    frames, samples = 60, 10
    chunk = max(steps // (frames * samples), 1)
    sway = []
    with writer.saving(fig, out / "shaking.gif", dpi=80):
        for _ in range(frames):
            for _ in range(samples):
                sim.step(chunk)
                u = sim.displacement[:, 0]
                sway.append(u[beam].mean() - u[base].mean())
            title = f"base {SHAKE['amplitude']:g} m/s² at {SHAKE['frequency']:g} Hz, t = {sim.time:.2f} s"
            draw_state(ax, snapshot(sim, 100), title)
            writer.grab_frame()
    plt.close(fig)
    state = sim.bars["state"]
    return {"shaking_peak_sway_mm": float(np.max(np.abs(sway)) * 1e3), "shaking_cracks": int(np.sum(sim.link_state == 2)), "shaking_yielded_segments": int(np.sum(state == 1))}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default="results/portal_frame")
    parser.add_argument("--rows", type=int, default=6)
    parser.add_argument("--quick", action="store_true", help="short runs of each part (a smoke test)")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # The quick push stops before the bars yield.
    push_time = PUSH_START + PUSH_RAMP / 2 + PUSH / PUSH_SPEED
    free_time, push_time, shake_time = (0.2, 0.25, 0.1) if args.quick else (1.0, push_time, 2.0)

    reference = elastic_period(H, L)
    clear = elastic_period(H - D / 2, L - D)
    # Sway mechanism: hinges at both column bases and below the beam, over the clear height.
    mechanism = 4.0 * M_N / (H - D / 2)
    free = free_vibration(args.rows, free_time)
    push = pushover(args.rows, push_time)
    shake = shaking(args.rows, shake_time, out)

    # The base shear rings with the frame's own vibration as cracks open: a running mean too.
    window = 9
    # (Divided by the samples each window holds, so that the ends are not pulled to zero.)
    smooth = np.convolve(push["base_shear"], np.ones(window), mode="same") / np.convolve(np.ones_like(push["base_shear"]), np.ones(window), mode="same")
    peak, smooth_peak = int(np.argmax(push["base_shear"])), int(np.argmax(smooth))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    ax[0].plot(free["time"], free["drift"] * 1e3)
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("beam sway (mm)")
    ax[0].set_title(f"T1 = {free['period_s']:.4f} s; elastic frame {reference['period_s']:.4f} s (centreline), {clear['period_s']:.4f} s (clear spans)", fontsize=9)
    drift = push["drift"] * 100 / H
    ax[1].plot(drift, push["base_shear"] / 1e3, color="0.75", lw=0.8, label="sampled")
    ax[1].plot(drift, smooth / 1e3, lw=1.5, label=f"running mean of {window}")
    ax[1].axhline(mechanism / 1e3, color="k", ls="--", lw=1, label=f"sway mechanism 4 M_n/h_clear = {mechanism / 1e3:.0f} kN")
    if push["first_yield"]:
        y = push["first_yield"]
        ax[1].plot(y["drift_m"] * 100 / H, y["base_shear_N"] / 1e3, "kv", label="first yield of a longitudinal bar")
    ax[1].legend(loc="lower right", fontsize=8)
    ax[1].set_xlabel("drift (% of column height)")
    ax[1].set_ylabel("base shear (kN)")
    ax[1].set_title(f"pushover at the left joint, {PUSH_SPEED} m/s", fontsize=9)
    fig.savefig(out / "period_and_pushover.png", dpi=110)
    fig2, ax2 = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    draw_state(ax2, push["final"], f"end of pushover ({push['drift'][-1] * 1e3:.0f} mm)")
    fig2.savefig(out / "pushover_final.png", dpi=110)

    y = push["first_yield"]
    summary = {
        "rows": args.rows,
        "period_s": free["period_s"],
        "elastic_frame_period_s": reference["period_s"],
        "period_error": free["period_s"] / reference["period_s"] - 1.0,
        "elastic_frame_period_clear_spans_s": clear["period_s"],
        "period_error_clear_spans": free["period_s"] / clear["period_s"] - 1.0,
        "mechanism_base_shear_kN": mechanism / 1e3,
        "peak_base_shear_kN": float(push["base_shear"][peak] / 1e3),
        "peak_over_mechanism": float(push["base_shear"][peak] / mechanism),
        "drift_at_peak_percent": float(drift[peak]),
        "peak_running_mean_kN": float(smooth[smooth_peak] / 1e3),
        "running_mean_peak_over_mechanism": float(smooth[smooth_peak] / mechanism),
        "drift_at_running_mean_peak_percent": float(drift[smooth_peak]),
        "first_yield_drift_percent": y and y["drift_m"] * 100 / H,
        "first_yield_base_shear_kN": y and y["base_shear_N"] / 1e3,
        "first_yield_at": y and y["at"],
        "yielded_segments_at_end": push["yielded"],
        "ruptured_segments_at_end": push["ruptured"],
        "final_drift_m": float(push["drift"][-1]),
        **shake,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
