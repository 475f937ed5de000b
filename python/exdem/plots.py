"""Figures drawn from a run's output folder (matplotlib)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Colours of broken links by failure mode (1 tension, 2 shear) and of damaged links.
MODE_COLOURS = {1: "tab:red", 2: "tab:blue"}
DAMAGED_COLOUR = "tab:orange"


def crack_map(run_dir: str | Path, ax=None, show_intact: bool = False):
    """Draw the elements (final positions, true radii) and the broken links of a run.

    Reads ``elements_final.csv`` and ``links_final.csv`` from ``run_dir``. Broken links are drawn
    as segments between the two element centres, red for tension and blue for shear; damaged
    (softening) links in orange. Returns the axes.
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    run_dir = Path(run_dir)
    elements = np.genfromtxt(run_dir / "elements_final.csv", delimiter=",", names=True)
    links = np.genfromtxt(run_dir / "links_final.csv", delimiter=",", names=True)
    elements, links = np.atleast_1d(elements), np.atleast_1d(links)
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    discs = [Circle((x, z), r) for x, z, r in zip(elements["x"], elements["z"], elements["r"])]
    ax.add_collection(PatchCollection(discs, facecolor="0.85", edgecolor="0.6", linewidth=0.3))
    xy = np.column_stack([elements["x"], elements["z"]])
    i, j = links["i"].astype(int), links["j"].astype(int)
    segments = np.stack([xy[i], xy[j]], axis=1)
    groups = [(links["state"] == 2) & (links["mode"] == m) for m in MODE_COLOURS]
    labels = ["broken in tension", "broken in shear"]
    if show_intact:
        intact = links["state"] == 0
        ax.add_collection(LineCollection(segments[intact], colors="0.5", linewidths=0.3))
    damaged = links["state"] == 1
    if damaged.any():
        ax.add_collection(LineCollection(segments[damaged], colors=DAMAGED_COLOUR, linewidths=1.0, label=f"damaged ({damaged.sum()})"))
    for (mode, colour), sel, label in zip(MODE_COLOURS.items(), groups, labels):
        if sel.any():
            ax.add_collection(LineCollection(segments[sel], colors=colour, linewidths=1.2, label=f"{label} ({sel.sum()})"))
    pad = elements["r"].max()
    ax.set_xlim(elements["x"].min() - pad, elements["x"].max() + pad)
    ax.set_ylim(elements["z"].min() - pad, elements["z"].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    if any(g.any() for g in groups) or damaged.any():
        ax.legend(loc="upper right", fontsize=8)
    return ax
