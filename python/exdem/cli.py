"""The ``exdem`` command: run, check and verify cases; post-process a run's sensors."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from . import __version__
from ._core import InputError, UnstableError
from .api import check, run, verify


def _finite(x):
    return x if isinstance(x, (int, float)) and math.isfinite(x) else None


def _cmd_run(args) -> int:
    summary = run(args.case, args.out, progress=sys.stderr.isatty())
    print(f"{summary['elements']} elements, {summary['steps']} steps in {summary['wall_time_s']:.1f} s")
    print(f"results in {args.out}: elements.pvd (ParaView), energy.csv, summary.json")
    return 0


def _cmd_check(args) -> int:
    s = check(args.case)
    print(f"case: {s['title'] or args.case}")
    print(f"elements: {s['elements']}   links: {s['links']}   walls: {s['walls']}   materials: {s['materials']}")
    for name, count, porosity, coordination in s["regions"]:
        print(f"  region {name}: {count} elements, porosity {porosity:.4f}, mean coordination {coordination:.2f}")
    print(f"dt: {s['dt']:.4e} s   critical 2/ω_max: {s['dt_critical']:.4e} s   CFL d_min/v_p: {s['dt_cfl']:.4e} s")
    if not s["power_converged"]:
        print(f"warning: the power iteration for ω_max stopped unconverged after {s['power_iterations']} iterations; the critical step may be too long: lower time.safety or give time.dt")
    stages = ", ".join(f"{n} ({k} steps)" for n, k in s["stages"])
    print(f"stages: {stages}")
    print(f"steps: {s['steps']}   estimated run time: {s['estimated_run_time_s']:.1f} s")
    if s["links"]:
        for warning in _unlinked_neighbours(args.case, [r[0] for r in s["regions"]]):
            print(f"warning: {warning}")
    return 0


def _unlinked_neighbours(case, regions: list[str]) -> list[str]:
    """Regions that touch but share no link: with a continuum law they would not hold together
    (e.g. a lattice layer whose first row sits too far above the layer below)."""
    import numpy as np

    from .api import Simulation

    sim = Simulation(case)
    groups, links, pos, r = sim.groups, sim.links, sim.position, sim.radius
    owner = np.full(sim.n, -1)
    for k, name in enumerate(regions):
        owner[groups[name]] = k
    pairs = {tuple(sorted(p)) for p in owner[links].tolist() if p[0] != p[1]} if len(links) else set()
    out = []
    for a in range(len(regions)):
        for b in range(a + 1, len(regions)):
            ia, ib = groups[regions[a]], groups[regions[b]]
            # Outlines that touch leave at most about 2r + √3 r between the nearest centres.
            reach = 4.0 * max(r[ia].max(), r[ib].max())
            lo_a, hi_a, lo_b, hi_b = pos[ia].min(0), pos[ia].max(0), pos[ib].min(0), pos[ib].max(0)
            touching = np.all(lo_a - reach <= hi_b) and np.all(lo_b - reach <= hi_a)
            if touching and (a, b) not in pairs:
                out.append(f"regions {regions[a]} and {regions[b]} touch but share no link; raise links.gap_tolerance if they should hold together")
    return out


def _cmd_verify(args) -> int:
    results = verify(args.ids)
    for r in results:
        if args.json:
            row = {k: r[k] for k in ("id", "measures", "reference", "source", "measured", "error", "tolerance", "passed")}
            for k in ("reference", "measured", "error", "tolerance"):
                row[k] = _finite(row[k])
            print(json.dumps(row), flush=True)
        else:
            mark = "PASS" if r["passed"] else "FAIL"
            print(f"{mark} {r['id']:<24} measured {r['measured']:.6g}  reference {r['reference']:.6g}  "
                  f"error {r['error']:.3e} (tolerance {r['tolerance']:.1e})")
            print(f"     {r['measures']}; reference: {r['source']}")
    if not args.json:
        passed = sum(r["passed"] for r in results)
        print(f"{passed} passed, {len(results) - passed} failed")
    return 0 if all(r["passed"] for r in results) else 1


def _cmd_modes(args) -> int:
    from .modes import modes, write

    result = modes(args.case, count=args.count)
    written = write(result, args.out)
    print(f"{result['free_dofs']} stiffened free dofs; lowest {args.count} modes of the linearised model:")
    for k, (f, t) in enumerate(zip(result["frequency_hz"], result["period_s"])):
        print(f"  mode {k + 1}: T = {t:.5g} s   f = {f:.5g} Hz")
    print(f"written: {', '.join(str(p) for p in written)}")
    return 0


def _cmd_post(args) -> int:
    from .post import post

    written = post(args.dir, out=args.out, start=args.start, fmax=args.fmax, b=args.b, figures=not args.no_figures)
    folder = written[0].parent
    print(f"{len(written)} files in {folder}:")
    for p in written:
        print(f"  {p.name}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="exdem", description="2-D Extended Distinct Element Method")
    parser.add_argument("--version", action="version", version=f"exdem {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run every stage of a case file")
    p.add_argument("case", type=Path)
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("check", help="validate a case file and print the model summary")
    p.add_argument("case", type=Path)
    p.set_defaults(func=_cmd_check)
    p = sub.add_parser("verify", help="run the verification suite")
    p.add_argument("ids", nargs="*", help="case ids or prefixes (default: all)")
    p.add_argument("--json", action="store_true", help="one JSON object per case per line")
    p.set_defaults(func=_cmd_verify)
    p = sub.add_parser("modes", help="natural periods and mode shapes of the linearised model (modes.csv, modes.vtp)")
    p.add_argument("case", type=Path)
    p.add_argument("--count", type=int, default=6, help="how many of the lowest modes (default 6)")
    p.add_argument("--out", type=Path, default=Path("modes"), help="output folder (default: ./modes)")
    p.set_defaults(func=_cmd_modes)
    p = sub.add_parser("post", help="response spectra, Fourier spectra and surface/base transfer function of a run's sensors")
    p.add_argument("dir", type=Path, help="run output folder (with sensor_*.csv)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: DIR/post)")
    p.add_argument("--start", type=float, default=0.0, help="drop history rows before this time, s (e.g. a gravity stage)")
    p.add_argument("--fmax", type=float, default=50.0, help="highest frequency of the Fourier spectra, Hz (default 50)")
    p.add_argument("--b", type=float, default=40.0, help="Konno–Ohmachi bandwidth coefficient (default 40)")
    p.add_argument("--no-figures", action="store_true", help="write CSV only")
    p.set_defaults(func=_cmd_post)
    # `exdem bench ...` hands its own options to exdem.bench (listed here for the help text).
    sub.add_parser("bench", help="speed on the shared peer benchmark problem: exdem bench --help")
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:
        from .bench import main as bench

        return bench(argv[1:])
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (InputError, FileNotFoundError) as e:
        print(f"exdem: error: {e}", file=sys.stderr)
        return 2
    except UnstableError as e:
        print(f"exdem: {e}", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"exdem: {e}", file=sys.stderr)
        return 4
    except KeyboardInterrupt:
        print("exdem: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
