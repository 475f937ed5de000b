"""The default demo: a reinforced-concrete portal frame on a layered soil deposit, gravity stage,
then the strong-motion window of the 1995 Kobe record (Nishi-Akashi, RSN 1111) at the compliant
base. Writes surface motion, response spectra, the surface/base transfer function against the 1-D
closed form, the frame's storey drift, its crack map and an animation, and prints where they are.

    python examples/site_response/run.py --out results/site_response
"""

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

import exdem  # noqa: E402
from exdem.plots import crack_map  # noqa: E402
from exdem.post import post, read_frames, read_sensor  # noqa: E402
from exdem.spectra import layered_transfer  # noqa: E402

HERE = Path(__file__).resolve().parent
FRAME_VIEW = (14.5, 25.5, 14.0, 21.0)  # x0, x1, z0, z1 of the close-ups of the frame (m)


def load_case() -> dict:
    return tomllib.loads((HERE / "case.toml").read_text(encoding="utf-8"))


def record_start(case: dict) -> float:
    """Model time at which the record starts (its `delay`)."""
    return float(case["absorbing"][0]["input_x_motion"]["delay"])


def broken_links(out: Path):
    """Times and cumulative counts of broken links (tension + shear) from energy.csv."""
    e = np.genfromtxt(out / "energy.csv", delimiter=",", names=True)
    return e["time"], e["broken_tension"] + e["broken_shear"]


def animate(out: Path, start: float, path: Path) -> None:
    """The deposit (horizontal displacement relative to the base since the record started) and the
    frame at its true positions, side by side."""
    frames = [(t, x, f) for t, x, f in read_frames(out, ("displacement", "radius", "region")) if t >= start - 1e-9]
    codes = json.loads((out / "summary.json").read_text())["codes"]["region"]
    soil = frames[0][2]["region"] != codes.index("frame")
    t_broken, n_broken = broken_links(out)
    z = frames[0][1][soil, 1]
    base_row = z < z.min() + 0.1

    def relative(f):
        u = f["displacement"][soil, 0]
        return u - u[base_row].mean()

    ref = relative(frames[0][2])
    scale = max(np.abs(relative(f) - ref).max() for _, _, f in frames) or 1.0
    fig, (ax, zoom) = plt.subplots(1, 2, figsize=(11, 3.9), width_ratios=[2.2, 1], constrained_layout=True)
    x0 = frames[0][1]
    sc = ax.scatter(x0[soil, 0], x0[soil, 1], c=np.zeros(soil.sum()), s=12, cmap="RdBu_r", vmin=-scale, vmax=scale)
    frame_dots = ax.scatter(x0[~soil, 0], x0[~soil, 1], s=1, c="k")
    fig.colorbar(sc, ax=ax, label="soil u_x − base u_x (m)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    title = fig.suptitle("")

    def draw(k):
        t, x, f = frames[k]
        sc.set_offsets(x[soil])
        sc.set_array(relative(f) - ref)
        frame_dots.set_offsets(x[~soil])
        zoom.clear()
        zoom.add_collection(PatchCollection([Circle(c, r) for c, r in zip(x, f["radius"])], facecolor=np.where(soil, "0.8", "0.3"), edgecolor="none"))
        zoom.set_xlim(*FRAME_VIEW[:2])
        zoom.set_ylim(*FRAME_VIEW[2:])
        zoom.set_aspect("equal")
        zoom.set_title(f"frame (true scale): {int(np.interp(t, t_broken, n_broken))} broken links", fontsize=9)
        title.set_text(f"t = {t - start:5.2f} s after the record starts")

    FuncAnimation(fig, draw, frames=len(frames)).save(path, writer=PillowWriter(fps=8), dpi=70)
    plt.close(fig)


def surface_motion(out: Path, start: float, path: Path) -> None:
    names = ("base", "surface", "footing", "beam")
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 7), sharex=True, constrained_layout=True)
    for ax, name in zip(axes, names):
        s = read_sensor(out / f"sensor_{name}.csv")
        keep = s["time"] >= start
        ax.plot(s["time"][keep] - start, s["ax"][keep], lw=0.7)
        ax.set_ylabel(f"{name} a_x (m/s²)", fontsize=9)
        ax.set_title(f"{name}: peak {np.abs(s['ax'][keep]).max():.2f} m/s²", fontsize=9)
    axes[-1].set_xlabel("time after the record starts (s)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def spectra_figure(post_dir: Path, path: Path) -> dict:
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    peaks = {}
    for name in ("base", "interface", "surface", "footing", "beam"):
        d = np.genfromtxt(post_dir / f"spectra_{name}.csv", delimiter=",", names=True)
        ax.loglog(d["period_s"], d["psa_x_m_s2"], label=name)
        peaks[name] = float(d["psa_x_m_s2"].max())
    ax.set_xlabel("period (s)")
    ax.set_ylabel("PSA, 5 % damping (m/s²)")
    ax.set_title("Response spectra of the horizontal motion")
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return peaks


def soil_column(case: dict, summary: dict) -> list:
    """The deposit under the free-field sensors as (thickness, V_s, ρ) from the surface down to the
    base sensor: the soil regions of the case (all but the frame) that the sensors' column crosses,
    top first."""
    materials = {m["name"]: m for m in case["material"]}
    base = next(s for s in summary["sensors"] if s["name"] == "base")

    def extent(region):
        if "rectangle" in region:
            x0, z0, x1, z1 = region["rectangle"]
            return x0, x1, z0, z1
        x, z = [p[0] for p in region["polygon"]], [p[1] for p in region["polygon"]]
        return min(x), max(x), min(z), max(z)

    column = [r for r in case["region"] if r["name"] != "frame" and extent(r)[0] <= base["x"] <= extent(r)[1]]
    layers = []
    for region in sorted(column, key=lambda r: -extent(r)[3]):
        m = materials[region["material"]]
        _, _, bottom, top = extent(region)
        vs = np.sqrt(m["E"] / (2 * (1 + m["nu"])) / m["rho"])
        layers.append((top - max(bottom, base["z"]), vs, m["rho"]))
    return layers


def peaks_below(freq: np.ndarray, tf: np.ndarray, fmax: float, count: int) -> list:
    """Frequencies of the first `count` resonances below fmax: local maxima that amplify more than
    twice (the ripples of the smoothed ratio near 1 are not resonances)."""
    inside = np.nonzero((tf[1:-1] > tf[:-2]) & (tf[1:-1] >= tf[2:]) & (freq[1:-1] < fmax) & (tf[1:-1] > 2.0))[0] + 1
    return [float(freq[i]) for i in inside[:count]]


def transfer_figure(case: dict, summary: dict, post_dir: Path, path: Path) -> dict:
    """The horizontal surface/base transfer function against the 1-D layered closed form with the
    shaking stage's mass-proportional damping; returns the first two resonances of both."""
    d = np.genfromtxt(post_dir / "transfer_surface_base.csv", delimiter=",", names=True)
    alpha = float(case["stage"][1]["mass_damping"])
    layers = soil_column(case, summary)
    fine = np.geomspace(0.3, 25, 2000)
    closed = layered_transfer(fine, layers, alpha, 0.0)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    ax.plot(d["frequency_hz"], d["tf_x"], label="exdem, Konno–Ohmachi smoothed (b = 40)")
    ax.plot(fine, closed, "k--", lw=1, label=f"1-D layered closed form (α = {alpha:g} 1/s)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(0.3, 25)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|surface / base| (horizontal)")
    ax.set_title("Free-field surface / base transfer function (base: within motion)")
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    # Each closed-form resonance against the model's nearest peak; the model's other peaks (2-D
    # effects of the frame on the soil and of the tied sides) are listed apart.
    expected, found = peaks_below(fine, closed, 12.0, 2), peaks_below(d["frequency_hz"], d["tf_x"], 12.0, 6)
    matched = [min(found, key=lambda f: abs(np.log(f / g))) for g in expected] if found else []
    return {"exdem_hz": matched, "closed_form_hz": expected, "other_peaks_hz": [f for f in found if f not in matched]}


def links_by_place(out: Path, summary: dict) -> dict:
    """Links of the concrete that are softening (a crack opening) or broken, and the footing–clay
    bonds broken, from links_final.csv and the region codes."""
    links = np.genfromtxt(out / "links_final.csv", delimiter=",", names=True)
    region = np.genfromtxt(out / "elements_final.csv", delimiter=",", names=True)["region"].astype(int)
    frame = summary["codes"]["region"].index("frame")
    ends = np.stack([region[links["i"].astype(int)], region[links["j"].astype(int)]]) == frame
    concrete, bond = ends.all(0), ends.any(0) & ~ends.all(0)
    return {
        "frame_cracking": int(np.sum(concrete & (links["state"] == 1))),
        "frame_broken": int(np.sum(concrete & (links["state"] == 2))),
        "interface": int(bond.sum()),
        "interface_broken": int(np.sum(bond & (links["state"] == 2))),
    }


def cracks_figure(out: Path, start: float, path: Path) -> None:
    fig, (ax, hist) = plt.subplots(1, 2, figsize=(11, 4), width_ratios=[1.3, 1], constrained_layout=True)
    crack_map(out, ax=ax)
    ax.set_xlim(*FRAME_VIEW[:2])
    ax.set_ylim(*FRAME_VIEW[2:])
    ax.set_title("crack map at the end (broken links)")
    e = np.genfromtxt(out / "energy.csv", delimiter=",", names=True)
    keep = e["time"] >= start
    for key, label in (("broken_tension", "tension"), ("broken_shear", "shear")):
        hist.plot(e["time"][keep] - start, e[key][keep], label=label)
    hist.set_xlabel("time after the record starts (s)")
    hist.set_ylabel("broken links (cumulative)")
    hist.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("results/site_response"))
    args = parser.parse_args()
    out = args.out
    wall = time.perf_counter()
    case = load_case()
    summary = exdem.run(HERE / "case.toml", out, progress=sys.stderr.isatty())
    engine_wall = time.perf_counter() - wall
    start = record_start(case)
    post_dir = out / "post"
    # Smoothed as the figure states; the base is held vertically, so post leaves tf_z NaN (unused).
    post(out, post_dir, start=start, fmax=25.0, smooth=40.0)
    surface_motion(out, start, out / "surface_motion.png")
    peaks = spectra_figure(post_dir, out / "spectra.png")
    resonances = transfer_figure(case, summary, post_dir, out / "transfer_function.png")
    cracks_figure(out, start, out / "cracks.png")
    animate(out, start, out / "animation.gif")
    drift = np.genfromtxt(post_dir / "drift_beam.csv", delimiter=",", names=True)
    facts = {
        "elements": summary["elements"],
        "links": summary["links"],
        "dt_s": summary["dt"],
        "steps": summary["steps"],
        "engine_wall_time_s": summary["wall_time_s"],
        "gravity_unbalanced_ratio": summary["stages"][0]["unbalanced_ratio"],
        "peak_psa_m_s2": peaks,
        "peak_storey_drift": float(np.abs(drift["drift_ratio"]).max()),
        "broken_links": summary["broken_links"],
        "first_resonances": resonances,
        "total_wall_time_s": time.perf_counter() - wall,
    }
    facts["links_by_place"] = links_by_place(out, summary)
    (out / "demo.json").write_text(json.dumps(facts, indent=2))
    where = facts["links_by_place"]
    print(f"portal frame on a layered deposit: {summary['elements']} elements, {summary['steps']} steps, {engine_wall:.0f} s engine, {facts['total_wall_time_s']:.0f} s in all")
    print(f"gravity stage ended at unbalanced-force ratio {facts['gravity_unbalanced_ratio']:.1e}")
    print("peak PSA (5 %): " + ", ".join(f"{k} {v:.2f} m/s²" for k, v in peaks.items()))
    print(f"frame: peak storey drift {100 * facts['peak_storey_drift']:.2f} %, {where['frame_cracking']} links cracking and {where['frame_broken']} broken in the concrete; "
          f"{where['interface_broken']} of {where['interface']} footing–clay bonds broken")  # fmt: skip
    others = f"; other peaks of the model {', '.join(f'{f:.2f}' for f in resonances['other_peaks_hz'])}" if resonances["other_peaks_hz"] else ""
    print("first resonances (Hz): exdem " + ", ".join(f"{f:.2f}" for f in resonances["exdem_hz"]) + "; 1-D closed form " + ", ".join(f"{f:.2f}" for f in resonances["closed_form_hz"]) + others)
    for name in ("surface_motion.png", "spectra.png", "transfer_function.png", "post/drift.png", "cracks.png", "animation.gif", "elements.pvd", "demo.json"):
        print(f"  {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
