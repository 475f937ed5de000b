"""Notched beam in three-point bending (the RILEM work-of-fracture test) with the elastic-wave law
and G_f tension softening: load–deflection curve, energy books and crack map.

    python examples/notched_beam/run.py --out results/notched_beam

The head at mid-span moves down at a constant speed; the load is the force the beam puts back on
it. The work of the load, W = ∫ P dδ, over the ligament area (the RILEM estimate of G_f) is set
beside the energy the cohesive cracks book and the G_f of the case.
"""

import argparse
import json
import time
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

import exdem  # noqa: E402

HERE = Path(__file__).resolve().parent
SPAN, DEPTH, NOTCH = 0.8, 0.2, 0.1  # support spacing, beam depth and notch depth in case.toml (m)
RECORDS = 400  # rows of the load–deflection history
MAGNIFY = 20.0  # displacements in the crack map


def bend(case: dict) -> tuple[exdem.Simulation, dict[str, np.ndarray]]:
    """Run the bending stage, recording load, deflection and energy terms as it goes."""
    sim = exdem.Simulation(case)
    head = sim.groups["head"]
    steps = sim.use_stage("bend")
    chunk = max(1, steps // RECORDS)
    rows = []
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        sim.step(k)
        done += k
        e = sim.energy()
        rows.append(
            (
                -sim.displacement[head, 1].mean(),
                e["boundary_work"],
                e["fracture_dissipated"],
                e["damping_dissipated"],
                e["elastic"],
                e["kinetic"],
            )
        )
    names = ["deflection", "boundary_work", "fracture_dissipated", "damping_dissipated", "elastic", "kinetic"]
    h = {name: np.array(column) for name, column in zip(names, zip(*rows))}
    # The mean load over each record, from the work of the head (the supports do none): the
    # force on the head itself rings with every break.
    travel = np.diff(h["deflection"], prepend=0.0)
    h["load"] = np.divide(np.diff(h["boundary_work"], prepend=0.0), travel, out=np.zeros_like(travel), where=travel > 1e-12)
    return sim, h


def draw(sim: exdem.Simulation, h: dict[str, np.ndarray], stats: dict, path: Path) -> None:
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True, gridspec_kw={"width_ratios": [1, 1, 1.5]})
    mm = 1e3 * h["deflection"]
    ax1.plot(mm, h["load"] / 1e3, "k-")
    ax1.plot(1e3 * stats["deflection_at_peak_m"], stats["peak_load_N"] / 1e3, "ro")
    ax1.set_xlabel("load-point deflection δ (mm)")
    ax1.set_ylabel("load P (kN)")
    ax1.set_title(f"load–deflection: peak {stats['peak_load_N'] / 1e3:.2f} kN")
    ax1.grid(alpha=0.3)
    for key, label in [("boundary_work", "work of the load"), ("fracture_dissipated", "opening the cracks"), ("damping_dissipated", "local damping"), ("elastic", "stored")]:
        ax2.plot(mm, h[key], label=label)
    ax2.axhline(stats["gf_times_ligament_J"], color="k", ls=":", label="G_f × ligament × thickness")
    ax2.set_xlabel("δ (mm)")
    ax2.set_ylabel("energy (J)")
    ax2.set_title("energy books")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    x = sim.position
    # Displacements magnified so that the opening crack shows.
    shown = sim.reference + MAGNIFY * (x - sim.reference)
    ax3.add_collection(PatchCollection([Circle(p, r) for p, r in zip(shown, sim.radius)], facecolor="0.85", edgecolor="0.6", linewidth=0.2))
    broken = sim.link_state == 2
    pairs = sim.links[broken]
    ax3.add_collection(LineCollection(np.stack([shown[pairs[:, 0]], shown[pairs[:, 1]]], axis=1), colors="r", linewidths=1.0, label=f"broken links ({broken.sum()})"))
    ax3.set_aspect("equal")
    ax3.set_xlim(shown[:, 0].min() - 0.01, shown[:, 0].max() + 0.01)
    ax3.set_ylim(shown[:, 1].min() - 0.01, shown[:, 1].max() + 0.01)
    ax3.set_title(f"crack at the end (displacements × {MAGNIFY:.0f})")
    ax3.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/notched_beam"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    case = tomllib.loads((HERE / "case.toml").read_text())
    thickness = case["model"]["depth"]
    fracture_energy = case["laws"]["elastic_wave"]["fracture_energy"]
    started = time.perf_counter()
    sim, h = bend(case)
    wall = time.perf_counter() - started
    peak = int(np.argmax(h["load"]))
    work = float(np.trapezoid(h["load"], h["deflection"]))
    ligament_area = (DEPTH - NOTCH) * thickness
    broken = sim.link_state == 2
    middle = sim.reference[sim.links].mean(axis=1)[:, 0]
    near = np.abs(middle - 0.5 * sim.reference[:, 0].max() - 0.5 * sim.reference[:, 0].min()) < 0.05
    stats = {
        "elements": sim.n,
        "steps": sim.step_count,
        "peak_load_N": float(h["load"][peak]),
        "deflection_at_peak_m": float(h["deflection"][peak]),
        "final_deflection_m": float(h["deflection"][-1]),
        "final_load_over_peak": float(h["load"][-1] / h["load"][peak]),
        # σ_N = 3 P S / (2 t (D − a)²): the nominal stress of the ligament as a beam.
        "nominal_strength_Pa": float(3.0 * h["load"][peak] * SPAN / (2.0 * thickness * (DEPTH - NOTCH) ** 2)),
        "work_of_load_J": work,
        "boundary_work_J": float(h["boundary_work"][-1]),
        "rilem_fracture_energy_J_m2": work / ligament_area,
        "fracture_energy_of_the_case_J_m2": fracture_energy,
        "cracks_booked_J": float(h["fracture_dissipated"][-1]),
        "gf_times_ligament_J": fracture_energy * ligament_area,
        "cracks_booked_over_gf_ligament": float(h["fracture_dissipated"][-1] / (fracture_energy * ligament_area)),
        "damping_dissipated_J": float(h["damping_dissipated"][-1]),
        "broken_links": int(broken.sum()),
        "broken_links_within_5_cm_of_the_ligament": int((broken & near).sum()),
        "wall_time_s": wall,
    }
    draw(sim, h, stats, args.out / "notched_beam.png")
    np.savetxt(args.out / "load_deflection.csv", np.column_stack(list(h.values())), delimiter=",", header=",".join(h), comments="")
    (args.out / "summary.json").write_text(json.dumps(stats, indent=2) + "\n")
    print(json.dumps(stats, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
