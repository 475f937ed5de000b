"""Granular column collapse: run the case, then measure the runout and draw the deposit.

    python examples/granular_column/run.py --out results/granular_column
"""

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

import exdem  # noqa: E402

HERE = Path(__file__).resolve().parent
L0, H0 = 0.2, 0.4  # column width and height in case.toml (m)


def runout(final: np.ndarray) -> dict:
    """Front of the deposit: the x behind which 99 % of the grains lie, and the farthest grain."""
    grains = final[final["region"] == 0]
    front = np.percentile(grains["x"] + grains["r"], 99.0)
    height = (grains["z"] + grains["r"]).max()
    return {
        "front_99_m": float(front),
        "front_max_m": float((grains["x"] + grains["r"]).max()),
        "final_height_m": float(height),
        "normalised_runout": float((front - L0) / L0),
        "aspect_ratio": H0 / L0,
    }


def draw(final: np.ndarray, path: Path, stats: dict) -> None:
    fig, ax = plt.subplots(figsize=(11, 3.6), constrained_layout=True)
    z0 = final["z"] - final["uz"]  # initial height colours the layers
    grains = final["region"] == 0
    bands = (np.floor(z0 / (H0 / 8)) % 2).astype(int)
    colours = np.where(grains, np.where(bands == 0, "#c8753a", "#3a6fc8"), "#555555")
    patches = [Circle((x, z), r) for x, z, r in zip(final["x"], final["z"], final["r"])]
    ax.add_collection(PatchCollection(patches, facecolors=colours, edgecolors="none"))
    ax.plot([0, 0, L0, L0], [0, H0, H0, 0], "k--", lw=1, label="initial column")
    ax.axvline(stats["front_99_m"], color="r", lw=1, label=f"front (99 %): {stats['front_99_m']:.3f} m")
    ax.set_xlim(-0.02, max(0.9, stats["front_99_m"] + 0.1))
    ax.set_ylim(-0.01, H0 + 0.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"Granular column, a = {stats['aspect_ratio']:.0f}: final deposit, (L_f − L_0)/L_0 = {stats['normalised_runout']:.2f}")
    ax.legend(loc="upper right")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("results/granular_column"))
    args = parser.parse_args()
    summary = exdem.run(HERE / "case.toml", args.out, progress=sys.stderr.isatty())
    final = np.genfromtxt(args.out / "elements_final.csv", delimiter=",", names=True)
    stats = runout(final)
    stats["wall_time_s"] = summary["wall_time_s"]
    stats["elements"] = summary["elements"]
    (args.out / "runout.json").write_text(json.dumps(stats, indent=2))
    draw(final, args.out / "deposit.png", stats)
    print(f"granular column: {summary['elements']} elements, {summary['steps']} steps, {summary['wall_time_s']:.1f} s wall time")
    print(f"runout (L_f - L_0)/L_0 = {stats['normalised_runout']:.2f} for a = {stats['aspect_ratio']:.0f}; final height {stats['final_height_m']:.3f} m")
    print(f"wrote {args.out / 'deposit.png'}, {args.out / 'runout.json'}, ParaView series {args.out / 'elements.pvd'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
