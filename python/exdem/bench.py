"""``exdem bench``: whole-run speed of exdem on the shared bonded benchmark of the peers
(../shared/peers/README.md): equal discs R = 0.01 m on a hexagonal lattice (spacing
2R(1 − 1e-3), so every neighbour pair overlaps by 1e-3 of 2R), E = 1e8 Pa, ν = 0.25,
ρ = 2000 kg/m³, perimeter fixed, gravity, dt = 1e-5 s, for each law (``--law``):

- ``element-springs``: plain contact, k_n = 1e6 N/m, k_s = 0.25 k_n (what LIGGGHTS and LAMMPS
  granular compute); its interactions are the contacts.
- ``pore-spring``: every neighbour pair linked (``[links] gap_tolerance = 0.01``), pore springs
  with c1, c2 calibrated from E and ν (plane stress: k_n = 0.770 E l, k_t = 0.2 k_n) and brittle
  breakage checked every step against strengths out of reach; element springs on with
  ``linked_pairs = "skip"`` (contact detection runs, linked pairs are left to the links).
- ``elastic-wave-paper``: the elastic-wave law on the same links, ``gradient = "paper"``,
  ``force = "paper"``.
- ``elastic-wave-conservative``: ``gradient = "cell"`` (the default), ``force = "conservative"``.

The elastic-wave rows use power-cell tributary areas (the cell gradient needs them); the others
disc areas, as the peers. ``--problem hex_elastic_wave``: the earlier elastic-wave problem
instead, a hexagonal block of N rows of N discs (odd rows N − 1), R = 5 mm, ν = 0.3, on a fixed
bottom row, conservative force form with ``--gradient`` cell or corrected.

    exdem bench [--law LAW ...] [--sizes 100 316] [--steps 1000 200] [--threads 1 2] [--json]

Each (law, size, threads) runs in a fresh process so that RAYON_NUM_THREADS takes effect; only
the stepping loop is timed, after 5 steps of warm-up. With ``--json``, one object per line:
law, problem, n, links (contacts for element springs), threads, steps, dt, wall_s,
particle_steps_per_s, link_steps_per_s, peak_rss_mb (the measuring process's peak resident
set, Python included), broken_links, load1 (1-minute load average at the end), machine, and
under their earlier names elements, contacts, interaction_steps_per_s.
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

import numpy as np

LAWS = ("element-springs", "pore-spring", "elastic-wave-paper", "elastic-wave-conservative")
ELEMENT_SPRINGS = {"kn": 1e6, "shear_ratio": 0.25, "skin": 0.002}
# Pore-spring strengths (Pa) out of reach: the breakage check runs every step and never fires
# (gravity loads the lattice to ~1e5 Pa at most; each row's broken_links shows it).
STRENGTH = 1e9
BONDED = {
    "pore-spring": {"element_springs": {**ELEMENT_SPRINGS, "linked_pairs": "skip"}, "pore_springs": {"breakage": "brittle"}},
    "elastic-wave-paper": {"elastic_wave": {"gradient": "paper", "force": "paper"}},
    "elastic-wave-conservative": {"elastic_wave": {"gradient": "cell", "force": "conservative"}},
}


def build(law: str, nx: int, nz: int) -> dict:
    r = 0.01
    s = 2 * r * (1 - 1e-3)
    rows, cols = np.meshgrid(np.arange(nz), np.arange(nx), indexing="ij")
    x = (cols * s + (rows % 2) * 0.5 * s).ravel()
    z = (rows * s * np.sqrt(3) / 2).ravel()
    perimeter = ((rows == 0) | (cols == 0) | (rows == nz - 1) | (cols == nx - 1)).ravel()
    material = {"name": "m", "E": 1e8, "nu": 0.25, "rho": 2000, "friction_angle": 30, "damping_ratio": 0.05}
    region = {"name": "lattice", "material": "m", "packing": "explicit", "x": x, "z": z, "r": np.full(x.size, r)}
    # Plane stress: at ν = 0.25 the calibrated pore springs have k_t = 0.2 k_n (plane strain: 0).
    case = {
        "title": f"peer benchmark {law} {nx} x {nz}",
        "model": {"tributary_area": "disc", "gravity": [0.0, -9.81], "plane": "stress"},
        "material": [material],
        "region": [region],
        "group": [{"name": "perimeter", "elements": np.flatnonzero(perimeter)}],
        "bc": [{"group": "perimeter", "kind": "fixed"}],
        "laws": {"element_springs": ELEMENT_SPRINGS},
        "time": {"dt": 1e-5},
        "stage": [{"name": "run", "steps": 1}],
    }
    if law in BONDED:
        case["links"] = {"gap_tolerance": 0.01}
        case["laws"] = BONDED[law]
    if law == "pore-spring":
        material.update(tensile_strength=STRENGTH, cohesion=STRENGTH)
    if law.startswith("elastic-wave"):
        case["model"]["tributary_area"] = "cell"
        region["rectangle"] = [x.min() - r, z.min() - r, x.max() + r, z.max() + r]
    return case


def build_wave(n: int, gradient: str) -> dict:
    r = 0.005
    return {
        "title": f"elastic-wave block {n} x {n}",
        "material": [{"name": "rock", "E": 1e8, "nu": 0.3, "rho": 2000}],
        "region": [{"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0.0, 0.0, 2 * r * n, (np.sqrt(3) * (n - 1) + 2) * r], "radius": r}],
        "group": [{"name": "base", "box": [-1.0, -1.0, 1e3, 1.5 * r]}],
        "bc": [{"group": "base", "kind": "fixed"}],
        "links": {"gap_tolerance": 0.01},
        "laws": {"elastic_wave": {"gradient": gradient}},
        "stage": [{"name": "run", "steps": 1}],
    }


def measure(problem: str, law: str, n: int, steps: int) -> dict:
    import exdem

    sim = exdem.Simulation(build(law, n, n) if problem == "peer_hex" else build_wave(n, problem.split(":")[1]))
    sim.step(5)  # contact lists built, caches warm
    t0 = time.perf_counter()
    sim.step(steps)
    wall = time.perf_counter() - t0
    links = len(sim.contacts()[0]) if law == "element-springs" else len(sim.links)
    row = {
        "law": law,
        "problem": problem,
        "n": sim.n,
        "links": links,
        "threads": int(os.environ.get("RAYON_NUM_THREADS", "0")) or os.cpu_count(),
        "steps": steps,
        "dt": sim.dt,
        "wall_s": wall,
        "particle_steps_per_s": sim.n * steps / wall,
        "link_steps_per_s": links * steps / wall,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "broken_links": int(np.count_nonzero(sim.link_state == 2)),
        "load1": os.getloadavg()[0],
        "machine": f"{platform.machine()} {os.cpu_count()} cores",
    }
    # The earlier rows' names, which tests/test_cli.py still reads.
    row.update(elements=row["n"], contacts=links, interaction_steps_per_s=row["link_steps_per_s"])
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="exdem bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--law", choices=LAWS, nargs="+", default=list(LAWS))
    p.add_argument("--problem", choices=["peer_hex", "hex_elastic_wave"], default="peer_hex")
    p.add_argument("--gradient", choices=["cell", "corrected"], default="cell", help="hex_elastic_wave: stage 1 of the law")
    p.add_argument("--sizes", type=int, nargs="+", default=[100, 316], help="N: an N x N lattice")
    p.add_argument("--steps", type=int, nargs="+", default=[1000, 200], help="one count for every size, or one per size")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--json", action="store_true")
    p.add_argument("--one", nargs=4, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.one:
        print(json.dumps(measure(a.one[0], a.one[1], int(a.one[2]), int(a.one[3]))))
        return 0
    if len(a.steps) not in (1, len(a.sizes)):
        p.error(f"--steps: give one count or one per size ({len(a.sizes)}), not {len(a.steps)}")
    if min(a.sizes + a.steps + a.threads) < 1:
        p.error("--sizes, --steps and --threads must be >= 1")
    steps = a.steps * len(a.sizes) if len(a.steps) == 1 else a.steps
    problem = a.problem if a.problem == "peer_hex" else f"{a.problem}:{a.gradient}"
    laws = a.law if a.problem == "peer_hex" else ["elastic-wave-conservative"]
    if not a.json:
        print(f"{'law':<26} {'n':>7} {'links':>7} {'threads':>7} {'steps':>6} {'particle-steps/s':>16} {'link-steps/s':>12} {'RSS MB':>7} {'load':>5}")
    for law in laws:
        for n, count in zip(a.sizes, steps):
            for t in a.threads:
                # One BLAS thread: numpy's idle BLAS threads otherwise spin beside the timed loop.
                # EXDEM_SERIAL_BELOW=0: the thread count asked for, even on a small lattice (exdem_core::threads).
                env = dict(os.environ, RAYON_NUM_THREADS=str(t), OPENBLAS_NUM_THREADS="1", EXDEM_SERIAL_BELOW="0")
                cmd = [sys.executable, "-m", "exdem.bench", "--one", problem, law, str(n), str(count)]
                out = subprocess.run(cmd, env=env, capture_output=True, text=True)
                if out.returncode != 0:
                    sys.stderr.write(out.stderr)
                    return out.returncode
                row = json.loads(out.stdout)
                if a.json:
                    print(json.dumps(row), flush=True)
                else:
                    print(f"{law:<26} {row['n']:>7} {row['links']:>7} {t:>7} {count:>6} {row['particle_steps_per_s']:>16.3g} "
                          f"{row['link_steps_per_s']:>12.3g} {row['peak_rss_mb']:>7.0f} {row['load1']:>5.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
