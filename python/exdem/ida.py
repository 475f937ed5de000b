"""Incremental dynamic analysis and collapse fragility of a sweep (``exdem post-sweep DIR``).

From ``DIR/results.parquet`` (or ``results.csv``) and ``DIR/sweep.json``:

* **IDA curves** — per record, the intensity of each run (the sweep's ``im``: scale factor, PGA or
  Sa(T1)) against its demand (``peak_drift`` unless told), in order of intensity, up to the first
  collapse (drawn as a flat line to the right: collapse is unbounded demand). ``ida_curves.csv``,
  ``ida.png``.
* **Fractiles** — at each intensity of the sweep, the 16, 50 and 84 % fractiles of the demand
  across records (empirical, by the inverted CDF: no interpolation between records); a record
  that collapsed at or below that intensity counts as infinite demand; a record without a run
  there is interpolated linearly between its runs (left out outside them). ``ida_fractiles.csv``.
* **Collapse fragility** — P(collapse | IM = x) = Φ(ln(x/θ)/β), fitted by maximum likelihood over
  every run's collapse flag (Bernoulli likelihood, ``scipy.optimize.minimize``): θ the median
  collapse intensity, β the dispersion. ``fragility.csv`` (observed fractions per intensity and the
  fitted curve), ``fragility.png``. When the collapses and survivals do not overlap in intensity
  the likelihood has no maximum (β → 0): θ is then the geometric mean of the highest survival and
  the lowest collapse and β is left empty, with a note.
* With ``[intensity] mce = S_MT`` in the sweep file: the collapse margin ratio CMR = θ / S_MT
  (FEMA P695 §7.3; not adjusted by the spectral shape factor).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ._core import InputError

G = 9.80665
FRACTILES = (0.16, 0.50, 0.84)


def fit_fragility(im, collapsed) -> dict:
    """Lognormal fragility by maximum likelihood: ``{"theta", "beta", "n", "collapsed",
    "identifiable", "note"}``. ``im`` > 0, ``collapsed`` booleans."""
    from scipy.optimize import minimize
    from scipy.stats import norm

    x = np.asarray(im, dtype=float)
    c = np.asarray(collapsed, dtype=bool)
    if x.size != c.size or x.size == 0:
        raise InputError(f"fragility: {x.size} intensities and {c.size} collapse flags; need as many, at least one")
    if not np.all(np.isfinite(x) & (x > 0)):
        raise InputError("fragility: intensities must be positive finite numbers")
    out = {"n": int(x.size), "collapsed": int(c.sum()), "theta": math.nan, "beta": math.nan, "identifiable": False, "note": ""}
    if c.all() or not c.any():
        out["note"] = "every run collapsed" if c.all() else "no run collapsed"
        return out
    lo, hi = x[~c].max(), x[c].min()
    if hi > lo:  # complete separation: the likelihood grows as beta -> 0
        out["theta"] = float(math.sqrt(lo * hi))
        out["note"] = f"no overlap of survivals (up to {lo:.4g}) and collapses (from {hi:.4g}): beta not identifiable, theta their geometric mean"
        return out
    lx = np.log(x)

    def nll(p):
        z = (lx - p[0]) / math.exp(p[1])
        return -(np.sum(norm.logcdf(z[c])) + np.sum(norm.logsf(z[~c])))

    start = np.array([0.5 * (np.log(lo) + np.log(hi)), math.log(max(0.1, float(np.std(lx)) or 0.4))])
    res = minimize(nll, start, method="Nelder-Mead", options={"xatol": 1e-8, "fatol": 1e-10, "maxiter": 4000})
    out.update(theta=float(math.exp(res.x[0])), beta=float(math.exp(res.x[1])), identifiable=bool(res.success))
    if not res.success:
        out["note"] = f"the optimiser did not converge: {res.message}"
    return out


def _load(run_dir: Path):
    import pandas as pd

    if (run_dir / "results.parquet").is_file():
        df = pd.read_parquet(run_dir / "results.parquet")
    elif (run_dir / "results.csv").is_file():
        df = pd.read_csv(run_dir / "results.csv")
    else:
        raise InputError(f"post-sweep {run_dir}: no results.parquet or results.csv (run exdem sweep --out {run_dir} first)")
    try:
        info = json.loads((run_dir / "sweep.json").read_text())
    except (OSError, ValueError):
        info = {}
    return df, info


def _im_label(info: dict) -> tuple[str, float]:
    """Axis label and the divisor from the table's m/s² (PGA, Sa shown in g)."""
    i = info.get("intensity", {})
    measure = i.get("measure", "scale")
    if measure == "pga":
        return "PGA (g)", G
    if measure == "sa":
        norm = ", FEMA P695 set median" if i.get("normalise") == "fema_p695" else ""
        return f"Sa(T1 = {i.get('period', '?')} s, {100 * i.get('damping', 0.05):g} %{norm}) (g)", G
    return "scale factor", 1.0


def _fractiles(curves: dict, grid: np.ndarray) -> np.ndarray:
    table = np.full((grid.size, len(FRACTILES)), np.nan)
    values = []
    for im, d, col in curves.values():
        v = np.full(grid.size, np.nan)
        ok = ~col
        if ok.any():
            inside = (grid >= im[ok].min() - 1e-12) & (grid <= im[ok].max() + 1e-12)
            v[inside] = np.interp(grid[inside], im[ok], d[ok])
        if col.any():
            v[grid >= im[col].min() - 1e-12] = np.inf
        values.append(v)
    values = np.array(values)
    for k in range(grid.size):
        column = values[:, k]
        column = column[~np.isnan(column)]
        if column.size:
            table[k] = np.quantile(column, FRACTILES, method="inverted_cdf")
    return table


def post_sweep(run_dir, out=None, edp: str = "peak_drift") -> dict:
    """IDA curves with fractiles and the collapse fragility of a sweep; returns the fit, the files
    written and the lines ``exdem post-sweep`` prints."""
    from .post import _pyplot as pyplot

    run_dir = Path(run_dir)
    df, info = _load(run_dir)
    if edp not in df.columns:
        raise InputError(f"--edp = {edp!r}: not a column of the results; numeric columns: {', '.join(c for c in df.columns if df[c].dtype.kind in 'fi')}")
    out = Path(out) if out is not None else run_dir / "post"
    out.mkdir(parents=True, exist_ok=True)
    label, unit = _im_label(info)
    usable = (df["status"] == "done") | (df.get("collapse_by", "") == "unstable")
    used = df[usable & df["im"].notna()].copy()
    lines = [f"{len(df)} runs, {len(used)} used ({int((~usable).sum())} failed otherwise or not run, left out)"]
    if used.empty:
        raise InputError(f"post-sweep {run_dir}: no finished run to draw")
    used["x"] = used["im"].astype(float) / unit
    used["c"] = used["collapse"].astype(bool)
    used["d"] = used[edp].astype(float)
    curves = {}
    rows = []
    # One curve per record and value of every other axis (a material value, a seed).
    others = [a for a in info.get("axes", []) if a not in ("record", "scale", "pga", "sa") and a in used.columns]
    used["curve"] = used["record"].astype(str)
    for a in others:
        used["curve"] += f" {a}=" + used[a].astype(str)
    for rec, g in used.groupby("curve", sort=True):
        g = g.sort_values("x")
        curves[rec] = (g["x"].to_numpy(), g["d"].to_numpy(), g["c"].to_numpy())
        rows += [(rec, x, d, c) for x, d, c in zip(*curves[rec])]
    grid = np.unique(used["x"].to_numpy())
    frac = _fractiles(curves, grid)
    written = [_csv(out / "ida_curves.csv", ["curve", "im", edp, "collapse"], rows)]
    written.append(_csv(out / "ida_fractiles.csv", ["im", f"{edp}_16", f"{edp}_50", f"{edp}_84"], [(x, *f) for x, f in zip(grid, frac)]))
    fit = fit_fragility(used["x"], used["c"])
    levels = [(x, int((used["x"] == x).sum()), int(used.loc[used["x"] == x, "c"].sum())) for x in grid]
    curve_x = np.geomspace(grid.min() / 2, grid.max() * 2, 200)
    p = _lognormal_cdf(curve_x, fit["theta"], fit["beta"])
    written.append(_csv(out / "fragility.csv", ["im", "runs", "collapsed", "fraction"], [(x, n, k, k / n) for x, n, k in levels]))
    written.append(_csv(out / "fragility_fit.csv", ["im", "probability"], list(zip(curve_x, p))))
    plt = pyplot()
    written.append(_figure_ida(plt, out, curves, grid, frac, label, edp, info))
    written.append(_figure_fragility(plt, out, levels, curve_x, p, fit, label))
    lines.append(f"median collapse intensity theta = {fit['theta']:.4g} ({label})" + (f", beta = {fit['beta']:.3f}" if math.isfinite(fit["beta"]) else ""))
    if fit["note"]:
        lines.append(f"note: {fit['note']}")
    mce = info.get("intensity", {}).get("mce")
    result = {"fit": fit, "im_label": label}
    if mce is not None:
        from .motion import parse_pga

        s_mt = parse_pga(mce) / unit
        result["mce"] = s_mt
        result["cmr"] = fit["theta"] / s_mt
        lines.append(f"collapse margin ratio CMR = theta / S_MT = {fit['theta']:.4g} / {s_mt:.4g} = {result['cmr']:.3f} (no spectral shape factor)")
    (out / "post_sweep.json").write_text(json.dumps({**result, "fit": {k: (v if not (isinstance(v, float) and math.isnan(v)) else None) for k, v in fit.items()},
                                                     "edp": edp, "runs_used": len(used)}, indent=1))  # fmt: skip
    written.append(out / "post_sweep.json")
    lines.append(f"{len(written)} files in {out}: " + ", ".join(p.name for p in written))
    return {**result, "files": written, "lines": lines}


def _lognormal_cdf(x, theta, beta):
    from scipy.stats import norm

    if not math.isfinite(theta):
        return np.full_like(np.asarray(x, float), np.nan)
    if not math.isfinite(beta):  # a step at theta
        return (np.asarray(x) >= theta).astype(float)
    return norm.cdf(np.log(np.asarray(x) / theta) / beta)


def _csv(path: Path, header: list[str], rows: list) -> Path:
    def cell(v):
        if isinstance(v, (bool, np.bool_)):
            return "true" if v else "false"
        if isinstance(v, (float, np.floating)):
            return "" if math.isnan(v) else ("inf" if math.isinf(v) else repr(float(v)))
        return str(v)

    path.write_text("\n".join([",".join(header)] + [",".join(cell(v) for v in r) for r in rows]) + "\n")
    return path


def _figure_ida(plt, out: Path, curves: dict, grid, frac, label: str, edp: str, info: dict) -> Path:
    fig, ax = plt.subplots(figsize=(6.5, 4.8), constrained_layout=True)
    finite = [d[~c] for _, d, c in curves.values() if (~c).any()]
    cap = 1.25 * max((float(np.max(d)) for d in finite), default=1.0) or 1.0
    scale = 100.0 if "drift" in edp else 1.0
    for rec, (x, d, c) in curves.items():
        ok = ~c
        line, = ax.plot(scale * d[ok], x[ok], "-o", ms=3, lw=0.9, alpha=0.8, label=rec if len(curves) <= 12 else None)
        if c.any():
            first = x[c].min()
            last_d = d[ok][x[ok] < first][-1] if (ok & (x < first)).any() else 0.0
            ax.plot([scale * last_d, scale * cap], [first, first], "--", color=line.get_color(), lw=0.8)
            ax.plot([scale * cap], [first], "x", color=line.get_color())
    styles = {0: ("k", ":"), 1: ("k", "-"), 2: ("k", "--")}
    for k, q in enumerate(FRACTILES):
        col = np.where(np.isinf(frac[:, k]), np.nan, frac[:, k])
        color, ls = styles[k]
        ax.plot(scale * col, grid, ls, color=color, lw=2.0 if k == 1 else 1.4, label=f"{int(100 * q)} %")
    ax.set_xlabel(f"{edp}" + (" (%)" if "drift" in edp else ""))
    ax.set_ylabel(label)
    ax.set_xlim(left=0)
    ax.set_title(f"IDA: {info.get('name', '')} ({len(curves)} records; x = collapse)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    path = out / "ida.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _figure_fragility(plt, out: Path, levels, curve_x, p, fit: dict, label: str) -> Path:
    fig, ax = plt.subplots(figsize=(6.0, 4.2), constrained_layout=True)
    x = [lv[0] for lv in levels]
    ax.plot(x, [k / n for _, n, k in levels], "o", label="observed fraction collapsed")
    if math.isfinite(fit["beta"]):
        ax.plot(curve_x, p, "-", label=f"lognormal MLE: θ = {fit['theta']:.3g}, β = {fit['beta']:.2f}")
    elif math.isfinite(fit["theta"]):
        ax.plot(curve_x, p, "-", label=f"no overlap of survivals and collapses: a step at θ = {fit['theta']:.3g}")
    ax.set_xscale("log")
    ax.set_xticks(x, [f"{v:g}" for v in x])
    ax.minorticks_off()
    ax.set_xlabel(label)
    ax.set_ylabel("P(collapse)")
    ax.set_ylim(-0.03, 1.03)
    ax.legend(fontsize=8)
    path = out / "fragility.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
