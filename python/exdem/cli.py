"""The ``exdem`` command: run, check and verify cases; post-process a run's sensors."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys
import threading
from pathlib import Path

from . import __version__
from ._core import InputError, UnstableError
from .api import Simulation, check, run, verify
from .setup_checks import case_document, setup_warnings


ALLOW_LARGE_HELP = "build a model above the size limits (2e6 elements, a contact grid of 1e8 cells), as [model] allow_large = true does"


def _finite(x):
    return x if isinstance(x, (int, float)) and math.isfinite(x) else None


def _cmd_run(args) -> int:
    # The engine draws a bar on a terminal and prints a plain progress line every 10 s otherwise.
    if args.resume is not None:
        if args.save_state is not None or args.initial_state is not None:
            raise InputError(f"--resume = {args.resume}: a resumed run goes on as it was started; --save-state and --initial-state are for a new run")
        if args.case is not None or args.out is not None:
            raise InputError(f"--resume = {args.resume}: give either CASE --out DIR or --resume DIR (the checkpoint holds the case), not both")
        args.out = args.resume
        summary = run(None, args.resume, progress=True, checkpoint_every=args.checkpoint_every, resume=True)
        r = summary["resumed_from"]
        print(f"resumed {args.resume} from its checkpoint at step {r['step']} (t = {r['time']:.6g} s)")
    elif args.case is None or args.out is None:
        raise InputError("run: give a case and --out DIR (exdem run CASE.toml --out DIR), or --resume DIR")
    else:
        summary = run(args.case, args.out, progress=True, checkpoint_every=args.checkpoint_every,
                      save_state=args.save_state, initial_state=args.initial_state)
        if args.initial_state is not None:
            s = summary["initial_state"]
            print(f"started from the gravity state {args.initial_state} at step {s['step']} (t = {s['time']:.6g} s)")
        if args.save_state is not None:
            print(f"gravity state (the end of stage {summary['stages'][0]['name']}) saved to {args.save_state}")
    for s in summary["stages"]:
        if s.get("equilibrium"):
            print(f"stage {s['name']}: until_unbalanced = {s['until_unbalanced']:g} {s['equilibrium']} (unbalanced ratio {s['unbalanced_ratio']:.2e} after {s['steps']} steps)")
    for warning in summary.get("warnings", []):
        print(f"warning: {warning}")
    print(f"results in {args.out}: elements.pvd (ParaView), energy.csv, summary.json")
    warned = f", {len(summary['warnings'])} warning(s) above" if summary.get("warnings") else ""
    print(f"{summary['elements']} elements, {summary['steps']} steps in {summary['wall_time_s']:.1f} s{warned}")
    return 0


def _cmd_check(args) -> int:
    s = check(args.case)
    print(f"case: {s['title'] or args.case}")
    print(f"estimated from the geometry before building: about {s['estimated_elements']:.0f} elements, {s['estimated_memory_gib'] * 1024:.0f} MiB")
    print(f"elements: {s['elements']}   links: {s['links']}   walls: {s['walls']}   materials: {s['materials']}")
    for name, count, porosity, coordination in s["regions"]:
        print(f"  region {name}: {count} elements, porosity {porosity:.4f}, mean coordination {coordination:.2f}")
    doc = case_document(args.case)
    groups = Simulation(args.case).groups
    for m in doc.get("member", []):
        print(f"  member {m['name']}: {len(groups[m['name']])} elements")
    for b in doc.get("bars", []):
        print(f"  bars {b['name']}: {len(groups[b['name']])} nodes in region {b['region']}")
    print(f"dt: {s['dt']:.4e} s   critical 2/ω_max: {s['dt_critical']:.4e} s   CFL d_min/v_p: {s['dt_cfl']:.4e} s")
    if not s["power_converged"]:
        print(f"warning: the Lanczos iteration for ω_max did not converge in {s['power_iterations']} steps; the critical step uses its upper residual bound")
    stages = ", ".join(f"{n} ({k} steps)" for n, k in s["stages"])
    print(f"stages: {stages}")
    print(f"steps: {s['steps']}   estimated run time: {s['estimated_run_time_s']:.1f} s")
    for warning in setup_warnings(doc, Simulation(args.case)):  # a fresh model: check ran steps
        print(f"warning: {warning}")
    return 0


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

    written = post(args.dir, out=args.out, start=args.start, fmax=args.fmax, smooth=args.smooth, damping=args.damping,
                   tf=args.tf, figures=not args.no_figures, animate=args.animate)  # fmt: skip
    info = json.loads(written[-1].read_text())  # post.json: what was used
    print(f"start {info['start_s']:g} s ({info['start_from']}), damping {100 * info['damping']:g} %, Fourier spectra and transfer functions {info['smoothing']}")
    for note in info["notes"]:
        print(f"note: {note}")
    print(f"{len(written)} files in {written[-1].parent}:")
    for p in written:
        print(f"  {p.name}")
    return 0


def _cmd_sweep(args) -> int:
    from .sweep import run_sweep

    df = run_sweep(args.sweep, args.out, scheduler=args.scheduler, workers=args.workers, threads=args.threads,
                   host=args.host, retry_failed=args.retry_failed)  # fmt: skip
    failed = int((df["status"] != "done").sum())
    print(f"{len(df)} runs, {len(df) - failed} done, {failed} failed or not run: {args.out / 'results.csv'}, {args.out / 'results.parquet'}")
    for row in df[df["status"] != "done"].head(10).itertuples():
        print(f"  {row.key} ({row.record}): {row.status}: {row.error}")
    return 0


def _cmd_post_sweep(args) -> int:
    from .ida import post_sweep

    info = post_sweep(args.dir, out=args.out, edp=args.edp)
    for line in info["lines"]:
        print(line)
    return 0


EXIT_STATUSES = """exit status: 0 done; 1 `exdem verify`: a case failed; 2 input error (a bad case, record or
option: one line `exdem: error: <field> = <value>: <rule>`); 3 the run (or the trial steps of
`exdem check`) became unstable; 4 a file could not be read or written; 5 an internal error of exdem
(please report it with the case); 130 interrupted."""


def _one_line(text: str, limit: int = 1000) -> str:
    """A message on one line: control characters and line separators (in names and values the
    engine echoes) written as escapes, ``\\n``, ``\\x00``, …; over ``limit`` characters, its
    middle (a long value) cut out, so the field at the start and the rule at the end stay."""
    text = re.sub(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]", lambda m: repr(m.group())[1:-1], str(text))
    return text if len(text) <= limit else f"{text[: limit * 2 // 3]} ... {text[-(limit // 3) :]}"


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (status 2), like every other error of exdem."""

    def error(self, message):
        self.exit(2, _one_line(f"exdem: error: {message} (usage: {' '.join(self.format_usage().split()[1:])})") + "\n")


def _terminate(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="exdem", description="2-D Extended Distinct Element Method", epilog=EXIT_STATUSES)
    parser.add_argument("--version", action="version", version=f"exdem {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run every stage of a case file")
    p.add_argument("case", type=Path, nargs="?", help="case file (not with --resume)")
    p.add_argument("--out", type=Path, help="output folder (required with a case)")
    p.add_argument("--checkpoint-every", type=float, metavar="T",
                   help="keep OUT/checkpoint.bin, the whole state of the run, replaced every T simulated seconds (docs/checkpoint.md)")
    p.add_argument("--resume", type=Path, metavar="DIR",
                   help="go on from DIR/checkpoint.bin of a run that was stopped; its outputs end as the uninterrupted run's")
    p.add_argument("--save-state", type=Path, metavar="STATE.bin",
                   help="run the first (gravity) stage only and save its end state, to start runs from (docs/checkpoint.md)")
    p.add_argument("--initial-state", type=Path, metavar="STATE.bin",
                   help="start from a saved gravity state of this case or of one that differs only after its first stage; "
                        "the outputs are the whole run's but the first stage's frames")
    p.add_argument("--allow-large", action="store_true", help=ALLOW_LARGE_HELP)
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("check", help="validate a case file and print the model summary")
    p.add_argument("case", type=Path)
    p.add_argument("--allow-large", action="store_true", help=ALLOW_LARGE_HELP)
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
    p = sub.add_parser("post", help="response spectra, Fourier spectra, transfer functions, drift, crack map (and animation) of a run")
    p.add_argument("dir", type=Path, help="run output folder (with sensor_*.csv)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: DIR/post)")
    p.add_argument("--start", type=float, default=None,
                   help="first time used, s; drift is zeroed there (default: where the record starts, from summary.json: "
                        "the earliest motion delay, else the end of the first of two or more stages, else 0)")
    p.add_argument("--fmax", type=float, default=50.0, help="highest frequency of the Fourier spectra, Hz (default 50)")
    p.add_argument("--smooth", "--b", dest="smooth", type=float, default=None, metavar="B",
                   help="Konno–Ohmachi smoothing of Fourier spectra and transfer functions, bandwidth B (e.g. 40; default: raw)")
    p.add_argument("--damping", type=float, default=0.05, help="damping ratio of the response spectra, a fraction (default 0.05)")
    p.add_argument("--tf", action="append", metavar="A/B",
                   help="transfer function |A| / |B| between two named sensors; repeatable (default: surface/base when both exist)")
    p.add_argument("--animate", action="store_true", help="also animation.gif of the VTK frames, coloured by displacement since the start")
    p.add_argument("--no-figures", action="store_true", help="write CSV only (no PNG, no crack map)")
    p.set_defaults(func=_cmd_post)
    p = sub.add_parser("sweep", help="run a sweep of cases (records, scales, case fields) on a Dask cluster: docs/sweeps.md")
    p.add_argument("sweep", type=Path, help="sweep file (TOML)")
    p.add_argument("--out", type=Path, required=True, help="output folder (runs/<key>/, results.csv, results.parquet)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler, tcp://host:port (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, help="worker processes of the local cluster (default: the machine's cores)")
    p.add_argument("--threads", type=int, default=1, help="engine threads per worker (RAYON_NUM_THREADS; default 1)")
    p.add_argument("--host", default="127.0.0.1", help="address the local cluster binds to (default 127.0.0.1: loopback only)")
    p.add_argument("--retry-failed", action="store_true", help="run again the runs that failed before (default: keep their record)")
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("post-sweep", help="IDA curves and a collapse fragility of a sweep's results (PNG + CSV)")
    p.add_argument("dir", type=Path, help="the sweep's output folder (results.parquet)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: DIR/post)")
    p.add_argument("--edp", default="peak_drift", help="demand column of the IDA curves (default peak_drift)")
    p.set_defaults(func=_cmd_post_sweep)
    # `exdem bench ...` hands its own options to exdem.bench (listed here for the help text).
    sub.add_parser("bench", help="speed on the shared peer benchmark problem: exdem bench --help")
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:
        from .bench import main as bench

        return bench(argv[1:])
    args = parser.parse_args(argv)
    # The engine's size check reads it (docs/case-format.md); set for this command only.
    allow_large, previous = getattr(args, "allow_large", False), os.environ.get("EXDEM_ALLOW_LARGE")
    if allow_large:
        os.environ["EXDEM_ALLOW_LARGE"] = "1"
    # SIGTERM (kill, a batch system's time limit) stops a run like Ctrl-C: the engine finishes
    # the step, writes its files and summary.json ("interrupted") and exdem exits with status 4.
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)

    def say(message: str) -> None:
        print(_one_line(message), file=sys.stderr)

    try:
        return args.func(args)
    except (InputError, FileNotFoundError) as e:
        say(f"exdem: error: {e}")
        return 2
    except UnstableError as e:
        say(f"exdem: {e}")
        return 3
    except OSError as e:
        say(f"exdem: {e}")
        return 4
    except KeyboardInterrupt:
        say("exdem: interrupted")
        return 130
    except RecursionError:
        say("exdem: error: the input is nested too deeply (tables or arrays within each other)")
        return 2
    except MemoryError:
        say("exdem: error: out of memory: the case, or a record file it names, is too large for this machine")
        return 2
    except Exception as e:  # a cause not caught where it arises: a bug, but never a traceback
        say(f"exdem: error: internal error ({type(e).__name__}: {e}); please report it with the case")
        return 5
    except BaseException as e:  # pyo3's PanicException: a bug in the engine (its message is above)
        if type(e).__name__ != "PanicException":
            raise
        say(f"exdem: error: internal error of the engine (panic: {e}); please report it with the case")
        return 5
    finally:
        if allow_large and previous is None:
            del os.environ["EXDEM_ALLOW_LARGE"]
        elif allow_large:
            os.environ["EXDEM_ALLOW_LARGE"] = previous


if __name__ == "__main__":
    sys.exit(main())
