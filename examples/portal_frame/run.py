"""One-bay reinforced-concrete portal frame (columns 4 m, beam 6 m, members 0.5 m square): one
hexagonal region of elastic-wave concrete (tension softening, crushing) with embedded bars, as
`exdem.portal_frame` builds it:

1. first period from free vibration, against a fine plane-stress finite-element model of the
   same outline (the reference of the `rc.portal_period` verification case);
2. pushover to 2 % drift (displacement-controlled push at beam level, with gravity), base shear
   vs drift, against the sway mechanism of the members' nominal moments (`exdem.rc_section`);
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
from exdem import portal_frame as pf  # noqa: E402
from exdem.rc_cases import fe_reference  # noqa: E402

H, L, D = pf.H, pf.L, pf.D
PUSH = 0.08  # the full push (m): 2 % drift
SHAKE = {"amplitude": 12.0, "frequency": 2.0}  # base acceleration (m/s², Hz)


def free_vibration(rows: int, duration: float) -> dict:
    sim = exdem.Simulation(pf.case(rows, "free", duration, gravity=False))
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
    sim = exdem.Simulation(pf.shake_case(rows, duration, SHAKE["amplitude"], SHAKE["frequency"]))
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
    free_time, push, shake_time = (0.2, 0.01, 0.1) if args.quick else (1.0, PUSH, 2.0)

    reference = fe_reference(pf.radius(args.rows))
    # Sway mechanism: hinges at both column bases (the held row's centres) and below the beam.
    clear = H - D / 2 - pf.radius(args.rows)
    nominal = exdem.rc_section(args.rows)["nominal_moment"]
    mechanism = 4.0 * nominal / clear
    free = free_vibration(args.rows, free_time)
    run = pf.pushover(args.rows, push)
    run["final"] = snapshot(run.pop("sim"), 10)
    shake = shaking(args.rows, shake_time, out)

    # The base shear rings with the frame's own vibration as cracks open: a running mean too.
    half = 6
    smooth = pf.running_mean(run["base_shear"], half)
    peak, smooth_peak = int(np.argmax(run["base_shear"])), int(np.argmax(smooth))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    ax[0].plot(free["time"], free["drift"] * 1e3)
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("beam sway (mm)")
    ax[0].set_title(f"T1 = {free['period_s']:.4f} s; plane-stress finite elements {reference['period']:.4f} s", fontsize=9)
    drift = run["drift"] * 100 / H
    ax[1].plot(drift, run["base_shear"] / 1e3, color="0.75", lw=0.8, label="sampled")
    ax[1].plot(drift, smooth / 1e3, lw=1.5, label=f"running mean of {2 * half + 1}")
    ax[1].axhline(mechanism / 1e3, color="k", ls="--", lw=1, label=f"sway mechanism 4 M_n/h = {mechanism / 1e3:.0f} kN")
    if run["first_yield"]:
        y = run["first_yield"]
        ax[1].plot(y["drift_m"] * 100 / H, y["base_shear_N"] / 1e3, "kv", label="first yield of a longitudinal bar")
    ax[1].legend(loc="lower right", fontsize=8)
    ax[1].set_xlabel("drift (% of column height)")
    ax[1].set_ylabel("base shear (kN)")
    ax[1].set_title(f"pushover at the left joint, {pf.PUSH_SPEED} m/s, gravity on", fontsize=9)
    fig.savefig(out / "period_and_pushover.png", dpi=110)
    fig2, ax2 = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    draw_state(ax2, run["final"], f"end of pushover ({run['drift'][-1] * 1e3:.0f} mm)")
    fig2.savefig(out / "pushover_final.png", dpi=110)

    y = run["first_yield"]
    summary = {
        "rows": args.rows,
        "elements_and_bar_nodes": run["elements"],
        "period_s": free["period_s"],
        "fe_period_s": reference["period"],
        "period_error": free["period_s"] / reference["period"] - 1.0,
        "nominal_moment_kNm": nominal / 1e3,
        "mechanism_base_shear_kN": mechanism / 1e3,
        "peak_base_shear_kN": float(run["base_shear"][peak] / 1e3),
        "drift_at_peak_percent": float(drift[peak]),
        "peak_running_mean_kN": float(smooth[smooth_peak] / 1e3),
        "running_mean_peak_over_mechanism": float(smooth[smooth_peak] / mechanism),
        "drift_at_running_mean_peak_percent": float(drift[smooth_peak]),
        "running_mean_at_end_kN": float(smooth[-1] / 1e3),
        "first_yield_drift_percent": y and y["drift_m"] * 100 / H,
        "first_yield_base_shear_kN": y and y["base_shear_N"] / 1e3,
        "first_yield_at": y and y["at"],
        "yielded_segments_at_end": run["yielded"],
        "ruptured_segments_at_end": run["ruptured"],
        "final_drift_m": float(run["drift"][-1]),
        **shake,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
