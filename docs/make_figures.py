"""Run the verification suite, draw one figure per case into docs/figures/, and refresh the
results table of docs/verification.md (between the `results:start` / `results:end` markers).

    .venv/bin/python docs/make_figures.py [ID ...]
"""

import platform
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import exdem  # noqa: E402

DOCS = Path(__file__).resolve().parent
FIGURES = DOCS / "figures"
PLOTS = {}


def plot(case_id):
    def register(f):
        PLOTS[case_id] = f
        return f

    return register


@plot("dem.collision_energy")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"] * 1e3, s["kinetic"] / s["kinetic"][0], lw=1.5)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("kinetic energy / initial")
    ax.set_title(f"Head-on elastic collision: final/initial − 1 = {r['error']:.1e}")


@plot("dem.restitution")
def _(r, ax):
    s = r["series"]
    z = np.linspace(0, 0.7, 200)
    from math import pi

    ax.plot(z, np.exp(-pi * z / np.sqrt(1 - z * z)), "k:", label="exp(−πζ/√(1−ζ²)) (force not cut)")
    ax.plot(s["zeta"], s["closed_form"], "k-", label="closed form, force cut at 0")
    ax.plot(s["zeta"], s["measured"], "o", label="exdem")
    ax.set_xlabel("damping ratio ζ")
    ax.set_ylabel("restitution coefficient e")
    ax.set_title(f"Restitution: worst relative error {r['error']:.1e}")
    ax.legend()


@plot("dem.incline")
def _(r, ax):
    s = r["series"]
    ax.plot(s["angle"], s["slid"], "o")
    ax.axvline(r["reference"], color="k", ls=":", label="arctan μ")
    ax.axvline(r["measured"], color="r", label=f"measured {r['measured']:.2f}°")
    ax.set_xlabel("incline angle (°)")
    ax.set_ylabel("slid (1) / stuck (0)")
    ax.set_title("Disc on an incline: bisection on the sliding angle")
    ax.legend()


@plot("dem.energy_drift")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"], s["drift"] * 100)
    ax.axhline(0.1, color="r", ls=":")
    ax.axhline(-0.1, color="r", ls=":", label="±0.1 %")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy change (%)")
    ax.set_title(f"80 bouncing discs, 1e5 undamped steps: max |ΔE|/E = {r['error']:.1e}")
    ax.legend()


@plot("dem.critical_dt")
def _(r, ax):
    n = np.arange(1, 21)
    omega = r["reference"] / np.sin(20 * np.pi / 42)
    ax.plot(n, omega * np.sin(n * np.pi / 42), "k.-", label="chain modes (closed form)")
    ax.axhline(r["measured"], color="r", label=f"power iteration: {r['measured']:.2f} rad/s")
    ax.set_xlabel("mode number")
    ax.set_ylabel("ω (rad/s)")
    ax.set_title(f"Critical step: ω_max error {r['error']:.1e}")
    ax.legend()


@plot("pore.two_disc")
def _(r, ax):
    s = r["series"]
    th = np.radians(s["theta"])
    ax.plot(s["theta"], np.cos(th), "k-", label="eq. 8: cos θ")
    ax.plot(s["theta"], np.sin(th), "k--", label="eq. 8: sin θ")
    ax.plot(s["theta"][::5], s["p_over_c1E"][::5], "o", label="Δp / (c1 E Δu)")
    ax.plot(s["theta"][::5], s["q_over_c2G"][::5], "s", label="Δq / (c2 G Δu)")
    ax.set_xlabel("link angle θ (°)")
    ax.set_ylabel("normalised force")
    ax.set_title(f"Two-disc check: worst error {r['error']:.1e}")
    ax.legend()


@plot("pore.rigid_rotation")
def _(r, ax):
    s = r["series"]
    ax.semilogy(s["angle"], np.maximum(s["force_ratio"], 1e-18), "o-", ms=3)
    ax.axhline(r["tolerance"], color="r", ls=":", label="1e-9 of the working force")
    ax.set_xlabel("rotation of the block (°)")
    ax.set_ylabel("largest force / working force")
    ax.set_title(f"Rigid rotation of an intact block: max {r['measured']:.1e}, {int(s['broken'][0])} links broken")
    ax.legend()


@plot("pore.hex_constants")
def _(r, ax):
    s = r["series"]
    g_over_e = s["G_over_E"][0]
    ratio = np.linspace(0, 8, 300)
    kappa = ratio * g_over_e
    ax.plot(ratio, (1 - kappa) / (3 + kappa), "k-", label="plane stress (1−κ)/(3+κ)")
    ax.plot(ratio, (1 - kappa) / 4, "k--", label="plane strain (1−κ)/4")
    ax.axhline(1 / 3, color="0.6", lw=0.8)
    ax.axhline(1 / 4, color="0.6", lw=0.8, ls="--")
    nu = s["nu_stress"]
    ax.plot(s["c2_over_c1"], nu, "o", label="measured (plane stress)")
    ax.plot(s["c2_over_c1"], nu / (1 + nu), "s", label="measured (plane strain)")
    ax.fill_between(ratio, 0.3, 0.45, color="tab:brown", alpha=0.15, label="soils, ν ≈ 0.3–0.45 (out of reach)")
    ax.set_xlabel("c2 / c1  (κ = k_t/k_n = (c2/c1)·G/E, here G/E = 1/2.4)")
    ax.set_ylabel("Poisson's ratio ν")
    ax.set_ylim(-0.6, 0.5)
    ax.set_title(f"Hexagonal pore-spring assembly: worst error {r['error']:.1e}")
    ax.legend(fontsize=8)


@plot("pore.bar_wave")
def _(r, ax):
    s = r["series"]
    t = s["time"] * 1e3
    ax.plot(t, s["v_station1"] * 1e3, label=f"x = {s['stations_x'][0]:.0f} m")
    ax.plot(t, s["v_station2"] * 1e3, label=f"x = {s['stations_x'][1]:.0f} m")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("particle velocity (mm/s)")
    ax.set_title(f"1-row bar: pulse speed {r['measured']:.1f} m/s vs lattice {r['reference']:.1f} m/s ({r['error']:.1e})")
    ax.legend()


@plot("pore.brazilian")
def _(r, ax):
    s = r["series"]
    ax.figure.set_size_inches(9, 4.2)
    ax.plot(s["displacement"] * 1e3, s["load"] / 1e3, label="load P")
    ax.set_xlabel("platen closure (mm)")
    ax.set_ylabel("load P (kN per m depth)")
    twin = ax.twinx()
    twin.plot(s["displacement"] * 1e3, s["cracks"], "r", lw=1, label="broken links")
    twin.set_ylabel("broken links", color="r")
    ax.set_title(f"σ_t,macro = 2P/πD = {r['measured'] / 1e6:.2f} MPa, link σ_t = {r['reference'] / 1e6:.2f} MPa")
    ax.set_xlim(0, 1.9 * s["displacement"].max() * 1e3)
    inset = ax.inset_axes([0.52, 0.02, 0.47, 0.96])
    inset.plot(s["element_x"], s["element_z"], ".", color="0.75", ms=2)
    m = s["crack_mode"]
    inset.plot(s["crack_x"][m == 1], s["crack_z"][m == 1], ".", color="tab:red", ms=3, label="tension")
    inset.plot(s["crack_x"][m == 2], s["crack_z"][m == 2], ".", color="tab:blue", ms=3, label="shear")
    inset.set_aspect("equal")
    inset.set_axis_off()
    inset.legend(fontsize=7, loc="lower right")


def _rows_error(r, ax, what):
    s = r["series"]
    ax.plot(s["rows"], s["error"] * 100, "o-")
    ax.axhline(r["tolerance"] * 100, color="r", ls=":", label="5 % target")
    ax.set_xlabel("element rows across the depth")
    ax.set_ylabel(f"{what} error vs Timoshenko (%)")
    ax.set_ylim(0, None)
    ax.legend()


@plot("pore.cantilever_deflection")
def _(r, ax):
    _rows_error(r, ax, "tip deflection")
    ax.set_title(f"Cantilever L/h = 10: 12 rows {r['error'] * 100:.1f} % (δ = {r['measured'] * 1e3:.4f} mm)")


@plot("pore.cantilever_frequency")
def _(r, ax):
    _rows_error(r, ax, "first frequency")
    ax.set_title(f"Cantilever L/h = 10: 12 rows {r['error'] * 100:.1f} % (f = {r['measured']:.3f} Hz vs {r['reference']:.3f} Hz)")


def table(results):
    rows = ["| id | measures | reference | measured | error | tolerance | result |", "|---|---|---|---|---|---|---|"]
    for r in results:
        rows.append(
            f"| `{r['id']}` | {r['measures']} | {r['reference']:.6g} | {r['measured']:.6g} | {r['error']:.2e} | "
            f"{r['tolerance']:.1e} | {'pass' if r['passed'] else '**FAIL**'} |"
        )
    rows.append("")
    rows.append(f"Measured with exdem {exdem.__version__} on {platform.machine()} ({platform.system()}), Python {platform.python_version()}.")
    return "\n".join(rows)


def main(ids):
    FIGURES.mkdir(exist_ok=True)
    results = exdem.verify(ids)
    for r in results:
        draw = PLOTS.get(r["id"])
        if draw is None:
            print(f"no figure for {r['id']}", file=sys.stderr)
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
        draw(r, ax)
        fig.savefig(FIGURES / f"{r['id']}.png", dpi=110)
        plt.close(fig)
        print(f"{r['id']}: error {r['error']:.3e} (tolerance {r['tolerance']:.1e}) {'pass' if r['passed'] else 'FAIL'}")
    if not ids:
        doc = DOCS / "verification.md"
        text = doc.read_text()
        new = re.sub(r"(<!-- results:start -->\n).*?(<!-- results:end -->)", lambda m: m.group(1) + table(results) + "\n" + m.group(2), text, flags=re.S)
        doc.write_text(new)
    return 0 if all(r["passed"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
