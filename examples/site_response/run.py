"""Seismic response of a layered deposit: gravity stage, then the 1995 Kobe record (Nishi-Akashi,
RSN 1111) at the rigid base. Writes surface motion, response spectra, the surface/base transfer
function and an animation, and prints where they are.

    python examples/site_response/run.py --out results/site_response
"""

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

import exdem  # noqa: E402
from exdem.post import post, read_frames, read_sensor  # noqa: E402

HERE = Path(__file__).resolve().parent


def animate(out: Path, start: float, path: Path) -> None:
    frames = [(t, x, f["displacement"]) for t, x, f in read_frames(out, ("displacement",)) if t >= start]
    base = frames[0][1] - frames[0][2]
    ref = frames[0][2]
    scale = max(np.abs(f[2][:, 0] - ref[:, 0]).max() for f in frames) or 1.0
    fig, ax = plt.subplots(figsize=(9, 3.8), constrained_layout=True)
    sc = ax.scatter(base[:, 0], base[:, 1], c=np.zeros(len(base)), s=3, cmap="RdBu_r", vmin=-scale, vmax=scale)
    fig.colorbar(sc, ax=ax, label="horizontal displacement relative to the end of gravity (m)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    title = ax.set_title("")

    def draw(k):
        t, _, u = frames[k]
        sc.set_offsets(base + 20.0 * (u - ref))
        sc.set_array(u[:, 0] - ref[:, 0])
        title.set_text(f"t = {t - start:5.2f} s after the record starts (deformation × 20)")
        return sc, title

    FuncAnimation(fig, draw, frames=len(frames), blit=False).save(path, writer=PillowWriter(fps=8))
    plt.close(fig)


def surface_motion(out: Path, start: float, path: Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True, constrained_layout=True)
    for ax, name in zip(axes, ("base", "surface")):
        s = read_sensor(out / f"sensor_{name}.csv")
        keep = s["time"] >= start
        ax.plot(s["time"][keep] - start, s["ax"][keep], lw=0.7)
        ax.set_ylabel(f"{name} a_x (m/s²)")
        ax.set_title(f"{name}: peak {np.abs(s['ax'][keep]).max():.2f} m/s²", fontsize=10)
    axes[-1].set_xlabel("time after the record starts (s)")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def spectra_figure(post_dir: Path, path: Path) -> dict:
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    peaks = {}
    for name in ("base", "interface", "surface"):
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


def transfer_figure(post_dir: Path, path: Path) -> None:
    """The horizontal surface/base transfer function against the 1-D layered closed form."""
    from exdem.spectra import layered_transfer

    d = np.genfromtxt(post_dir / "transfer_surface_base.csv", delimiter=",", names=True)
    # The shaking stage's Rayleigh damping: ζ = 5 % at 1 and 20 Hz.
    w1, w2 = 2 * np.pi * 1.0, 2 * np.pi * 20.0
    alpha, beta = 2 * 0.05 * w1 * w2 / (w1 + w2), 2 * 0.05 / (w1 + w2)
    # From the surface down to the base sensor (the base row, 0.25 m above the outline's bottom).
    layers = [(15.0 - 8.73, np.sqrt(1.17e8 / 2.7 / 1800), 1800.0), (8.73 - 0.25, np.sqrt(5.0e8 / 2.6 / 2000), 2000.0)]
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    ax.plot(d["frequency_hz"], d["tf_x"], label="exdem, Konno–Ohmachi smoothed (b = 40)")
    ax.plot(d["frequency_hz"], layered_transfer(d["frequency_hz"], layers, alpha, beta), "k--", lw=1, label="1-D layered closed form")
    ax.set_xscale("log")
    ax.set_xlim(0.3, 25)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|surface / base| (horizontal)")
    ax.set_title("Surface/base transfer function (base: within motion)")
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("results/site_response"))
    args = parser.parse_args()
    out = args.out
    summary = exdem.run(HERE / "case.toml", out, progress=sys.stderr.isatty())
    start = 1.0  # the record's delay in case.toml
    post_dir = out / "post"
    post(out, post_dir, start=start, fmax=25.0)
    surface_motion(out, start, out / "surface_motion.png")
    peaks = spectra_figure(post_dir, out / "spectra.png")
    transfer_figure(post_dir, out / "transfer_function.png")
    animate(out, start, out / "animation.gif")
    facts = {
        "elements": summary["elements"],
        "steps": summary["steps"],
        "wall_time_s": summary["wall_time_s"],
        "gravity_unbalanced_ratio": summary["stages"][0]["unbalanced_ratio"],
        "peak_psa_m_s2": peaks,
    }
    (out / "demo.json").write_text(json.dumps(facts, indent=2))
    print(f"site response: {summary['elements']} elements, {summary['steps']} steps, {summary['wall_time_s']:.0f} s wall time")
    print(f"gravity stage ended at unbalanced-force ratio {facts['gravity_unbalanced_ratio']:.1e}")
    print("peak PSA (5 %): " + ", ".join(f"{k} {v:.2f} m/s²" for k, v in peaks.items()))
    for name in ("surface_motion.png", "spectra.png", "transfer_function.png", "animation.gif", "elements.pvd", "demo.json"):
        print(f"  {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
