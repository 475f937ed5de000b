"""``exdem bench``: whole-run speed of exdem on the shared peer benchmark problem (../shared/peers/README.md):
equal discs R = 0.01 m on a hexagonal lattice (spacing 2R(1 − 1e-3), so every neighbour pair is
a pre-overlapped contact), k_n = 1e6 N/m, k_s = 0.25 k_n, perimeter fixed, gravity, dt = 1e-5 s.
This is the problem LIGGGHTS and LAMMPS (granular) run with linear contacts and tangential
history; only the stepping loop is timed.

``--problem hex_elastic_wave``: the elastic-wave law instead (whole steps: stage 1, stage 2,
integration), on a hexagonal block of N rows of N discs (odd rows N − 1), R = 5 mm (E = 1e8 Pa, ν = 0.3) standing on a
fixed bottom row under gravity, linked to its six neighbours, with ``--gradient`` cell (the
default) or corrected; its interactions are the links.

    exdem bench [--problem peer_hex_dem] [--sizes 100 316] [--threads 1 2] [--steps 1000 200] [--json]

Each (size, threads) runs in a fresh process so that RAYON_NUM_THREADS takes effect. With
``--json``, one object per line: problem, elements, contacts (the links, for the elastic-wave
problem), steps, threads, wall_s, particle_steps_per_s, interaction_steps_per_s, load1, machine.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np


def build(nx: int, nz: int) -> dict:
    r = 0.01
    s = 2 * r * (1 - 1e-3)
    rows, cols = np.meshgrid(np.arange(nz), np.arange(nx), indexing="ij")
    x = (cols * s + (rows % 2) * 0.5 * s).ravel()
    z = (rows * s * np.sqrt(3) / 2).ravel()
    perimeter = ((rows == 0) | (cols == 0) | (rows == nz - 1) | (cols == nx - 1)).ravel()
    return {
        "title": f"peer benchmark {nx} x {nz}",
        "model": {"tributary_area": "disc", "gravity": [0.0, -9.81]},
        "material": [{"name": "m", "E": 1e8, "nu": 0.25, "rho": 2000, "friction_angle": 30, "damping_ratio": 0.05}],
        "region": [{"name": "lattice", "material": "m", "packing": "explicit", "x": x, "z": z, "r": np.full(x.size, r)}],
        "group": [{"name": "perimeter", "elements": np.flatnonzero(perimeter)}],
        "bc": [{"group": "perimeter", "kind": "fixed"}],
        "laws": {"element_springs": {"kn": 1e6, "shear_ratio": 0.25, "skin": 0.002}},
        "time": {"dt": 1e-5},
        "stage": [{"name": "run", "steps": 1}],
    }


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


def measure(problem: str, n: int, steps: int) -> dict:
    import exdem

    wave = problem != "peer_hex_dem"
    sim = exdem.Simulation(build_wave(n, problem.split(":")[1]) if wave else build(n, n))
    sim.step(5)  # contact lists built, caches warm
    pairs = sim.links if wave else sim.contacts()[0]
    t0 = time.perf_counter()
    sim.step(steps)
    wall = time.perf_counter() - t0
    return {
        "problem": problem,
        "elements": sim.n,
        "contacts": int(len(pairs)),
        "steps": steps,
        "threads": int(os.environ.get("RAYON_NUM_THREADS", "0")) or os.cpu_count(),
        "wall_s": wall,
        "particle_steps_per_s": sim.n * steps / wall,
        "interaction_steps_per_s": len(pairs) * steps / wall,
        "load1": os.getloadavg()[0],
        "machine": f"{platform.machine()} {os.cpu_count()} cores",
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="exdem bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--problem", choices=["peer_hex_dem", "hex_elastic_wave"], default="peer_hex_dem")
    p.add_argument("--gradient", choices=["cell", "corrected"], default="cell", help="hex_elastic_wave: stage 1 of the law")
    p.add_argument("--sizes", type=int, nargs="+", default=[100, 316])
    p.add_argument("--steps", type=int, nargs="+", default=[1000, 200])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--json", action="store_true")
    p.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.one:
        print(json.dumps(measure(a.one[0], int(a.one[1]), int(a.one[2]))))
        return 0
    problem = a.problem if a.problem == "peer_hex_dem" else f"{a.problem}:{a.gradient}"
    for n, steps in zip(a.sizes, a.steps):
        for t in a.threads:
            # One BLAS thread: numpy's idle BLAS threads otherwise spin beside the timed loop.
            env = dict(os.environ, RAYON_NUM_THREADS=str(t), OPENBLAS_NUM_THREADS="1")
            out = subprocess.run([sys.executable, "-m", "exdem.bench", "--one", problem, str(n), str(steps)], env=env, capture_output=True, text=True, check=True)
            row = json.loads(out.stdout)
            if a.json:
                print(json.dumps(row), flush=True)
            else:
                print(f"N = {row['elements']:>6}  {'links' if a.problem != 'peer_hex_dem' else 'contacts'} = {row['contacts']:>6}  threads = {t}  "
                      f"{row['particle_steps_per_s']:.3g} particle-steps/s  {row['interaction_steps_per_s']:.3g} interaction-steps/s  "
                      f"(load {row['load1']:.1f})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
