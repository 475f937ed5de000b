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


def energy_drift(r, ax, title):
    s = r["series"]
    ax.plot(s["time"], s["drift"] * 100)
    ax.axhline(0.1, color="r", ls=":")
    ax.axhline(-0.1, color="r", ls=":", label="±0.1 %")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy change (%)")
    ax.set_title(f"{title}: max |ΔE|/E = {r['error']:.1e}")
    ax.legend()


@plot("dem.energy_drift")
def _(r, ax):
    energy_drift(r, ax, "80 bouncing discs, 1e5 undamped steps")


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


@plot("seismic.spectrum")
def _(r, ax):
    s = r["series"]
    ax.loglog(s["periods"], s["psa_reference"] / 9.80665, "k-", lw=3, alpha=0.35, label="eqsig 1.2.17 (Nigam–Jennings)")
    ax.loglog(s["periods"], s["psa"] / 9.80665, "r.", label="exdem.spectra")
    ax.set_xlabel("period (s)")
    ax.set_ylabel("PSA (g), 5 % damping")
    err = ax.twinx()
    err.semilogy(s["periods"], np.maximum(s["worst_per_period"], 1e-17), "b:", label="worst difference, 44 components")
    err.set_ylabel("relative difference", color="b")
    ax.set_title(f"RSN 1111 Kobe, Nishi-Akashi (a); FEMA P695 far-field worst {r['error']:.1e}")
    ax.legend(loc="lower left")
    err.legend(loc="lower right")


@plot("seismic.readers")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"], s["exdem"] * 100, lw=2.5, alpha=0.4, label="exdem.motion.read_knet")
    ax.plot(s["time"], s["obspy"] * 100, "k", lw=0.5, label="obspy 1.5.1 (counts × calib, mean removed)")
    ax.set_xlabel("time from record start (s)")
    ax.set_ylabel("acceleration (gal)")
    ax.set_title(f"K-NET AKT013 1996-08-11 E–W: largest difference {r['error']:.1e} (relative)")
    ax.legend(loc="upper right")


@plot("seismic.column_f1")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"], s["surface_displacement"] * 1e3)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("surface displacement (mm)")
    ax.set_title(f"20 m column, free vibration: f₁ = {r['measured']:.4f} Hz (V_s/4H = 2.5 Hz)")


@plot("seismic.column_transfer")
def _(r, ax):
    s = r["series"]
    ax.plot(s["frequency"], s["closed_form"], "k-", label="closed form 1/|cos kH|")
    ax.plot(s["frequency"], s["measured"], "r--", label="exdem (elastic-wave law)")
    for k in (1, 3, 5):
        ax.axvline(2.5 * k, color="0.8", lw=0.8)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|surface / base|")
    ax.set_title(f"Transfer function, Rayleigh ζ = 5 %: max difference {r['error'] * 100:.1f} % of the peak")
    ax.legend()


@plot("seismic.absorbing_base")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"], s["energy_left"] * 100)
    ax.axhline(5, color="r", ls=":", label="5 % limit")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy left in the column (%)")
    ax.set_title(f"S pulse through a Lysmer base: {r['measured'] * 100:.1f} % reflected")
    ax.legend()


@plot("seismic.recorder")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"], s["unfiltered"], color="0.75", lw=0.8, label="unfiltered samples (aliased)")
    ax.plot(s["time"], s["reference"], "k", lw=2.5, alpha=0.35, label="1 Hz part of the input")
    ax.plot(s["time"], s["recorded"], "C0", lw=1, label="recorded (filtered)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("acceleration (m/s²)")
    ax.legend(fontsize=8)
    ax.set_title(f"Recorder, interval 200 steps: worst error {r['error'] * 100:.2f} % of the peak", fontsize=9)


@plot("seismic.interface_energy")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"], s["growth_linked"], lw=0.8, label="linked (interface law)")
    ax.plot(s["time"], s["growth_contact"], lw=0.8, label="contact")
    ax.axhline(r["tolerance"], color="r", ls=":", label="tolerance")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy rise / pluck energy")
    ax.legend(fontsize=8)
    ax.set_title(f"Block swaying on the soil, 1e5 undamped steps: worst {r['error']:.1e}", fontsize=9)


@plot("seismic.free_field")
def _(r, ax):
    s = r["series"]
    t, e, tied = s["time"], s["errors"], s["tied_edge_errors"]
    ax.plot(t, s["column"] * 1e3, color="k", lw=3, alpha=0.3, label="tied 1-D column, centre")
    for name, err in zip(["left", "centre", "right"], e):
        ax.plot(t, s[name] * 1e3, lw=1, label=f"section with free-field sides, {name} ({err * 100:.1f} %)")
    ax.plot(t, s["column_left"] * 1e3, "k:", lw=1, label=f"tied column, its edge ({tied[0] * 100:.1f} %)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("surface velocity v_x (mm/s)")
    ax.set_title("Free-field sides: Ricker outcrop input; inset: surface pulse")
    ax.legend(fontsize=6, loc="upper left")
    inset = ax.inset_axes([0.66, 0.52, 0.32, 0.4])
    inset.semilogy(s["radiation_time"], s["energy_left_free_field"] * 100, label="free-field sides")
    inset.semilogy(s["radiation_time"], s["energy_left_tied"] * 100, label="tied sides")
    inset.set_xlabel("time (s)", fontsize=6)
    inset.set_ylabel("energy left (%)", fontsize=6)
    inset.tick_params(labelsize=6)
    inset.legend(fontsize=5)


@plot("seismic.gravity")
def _(r, ax):
    s = r["series"]
    ax.plot(s["szz_ratio"], s["depth"], ".", ms=2, label="σ_zz / ρgz")
    ax.plot(s["k0_ratio"], s["depth"], ".", ms=2, label="(σ_xx/σ_zz) / K0")
    ax.axvline(1.0, color="k", lw=0.8)
    ax.invert_yaxis()
    ax.set_xlabel("measured / theory")
    ax.set_ylabel("depth (m)")
    w = s["worst"]
    ax.set_title(f"Gravity stage: σ_zz within {w[0] * 100:.2f} %, K0 within {w[1] * 100:.2f} %")

@plot("seismic.hysteretic_damping")
def _(r, ax):
    s = r["series"]
    f, zeta = s["frequency"], s["damping_ratio"]
    for k, fk in enumerate(f):
        t, u = s[f"time_{fk:.1f}Hz"], s[f"surface_{fk:.1f}Hz"]
        if k in (0, 2, 4):
            inset = ax.inset_axes([0.06 + 0.31 * (k // 2), 0.62, 0.27, 0.32])
            inset.plot(t * fk, u / np.abs(u).max(), lw=0.7)
            inset.set_title(f"{fk:.1f} Hz", fontsize=6)
            inset.tick_params(labelsize=5)
    fr = np.geomspace(0.4, 25, 200)
    w1, w2 = 2 * np.pi * 0.5, 2 * np.pi * 20
    alpha, beta = 2 * 0.05 * w1 * w2 / (w1 + w2), 2 * 0.05 / (w1 + w2)
    ax.semilogx(fr, alpha / (2 * 2 * np.pi * fr) + beta * 2 * np.pi * fr / 2, "--", color="0.5", label="Rayleigh 5 % at 0.5 and 20 Hz")
    ax.semilogx(f, zeta, "o", label="local damping κ = 0.05π, measured")
    ax.axhline(0.05, color="k", lw=0.8, label="target 5 %")
    ax.set_ylim(0, 0.15)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("damping ratio")
    ax.legend(fontsize=6, loc="lower center")
    ax.set_title(f"Local damping: ζ within {r['error'] * 100:.1f} % of 5 % over 0.5–20 Hz (insets: u/u₀ over 4 periods)", fontsize=8)


WAVE_VARIANTS = ["small strain", "corotational"]
GRADIENTS = ["corrected", "cell", "paper"]


@plot("wave.patch")
def _(r, ax):
    s = r["series"]
    names = []
    for k in range(len(s["variant"])):
        v = int(s["variant"][k])
        names.append(f"{WAVE_VARIANTS[v // 6]}\n{GRADIENTS[v % 6 // 2]} grad\n{'paper' if v % 2 else 'cons.'} force")
    x = np.arange(len(names))
    ax.bar(x - 0.2, np.maximum(s["stress_error"], 1e-17), 0.4, label="stress error (relative)")
    ax.bar(x + 0.2, np.maximum(s["interior_force"], 1e-17), 0.4, label="interior force / |σ| r l")
    ax.axhline(1e-10, color="r", ls=":", label="1e-10")
    ax.set_yscale("log")
    ax.set_xticks(x, names, fontsize=6)
    ax.set_title(f"Patch test, random packing: worst of stress error and interior force {r['error']:.1e} (cell gradient)", fontsize=9)
    ax.legend(fontsize=7)


@plot("wave.two_disc")
def _(r, ax):
    s = r["series"]
    x = np.arange(len(s["dp"]))
    ax.plot(x, np.abs(s["dp"]), "o", label="|Δp| exdem (eq. 9 set-up)")
    ax.plot(x, np.abs(s["dq"]), "s", label="|Δq| exdem (eq. 9 set-up)")
    ax.plot(x, np.abs(s["dp_normalised"]), "x", label="Δp normalised sum (= 0)")
    labels = [f"r2/r1={a:g}\nθ={t:g}°" for a, t in zip(s["r2_over_r1"], s["theta"])]
    ax.set_xticks(x, labels, fontsize=6)
    ax.set_ylabel("force increment (N per m depth), Δu = 1 mm")
    ax.set_title(f"Two discs, paper eq. 9: largest error {r['error']:.1e}")
    ax.legend(fontsize=7)


@plot("wave.momentum")
def _(r, ax):
    s = r["series"]
    ax.semilogy(s["time"] * 1e3, np.maximum(s["linear"], 1e-18), label="linear momentum")
    ax.semilogy(s["time"] * 1e3, np.maximum(s["angular"], 1e-18), label="angular momentum")
    ax.axhline(1e-12, color="r", ls=":", label="1e-12")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("relative change")
    ax.set_title(f"Conservative form, free random block: {r['error']:.1e}")
    ax.legend()


@plot("wave.energy")
def _(r, ax):
    energy_drift(r, ax, "Conservative form, 1e5 undamped steps")


@plot("wave.rigid_rotation")
def _(r, ax):
    s = r["series"]
    ax.semilogy(s["angle"], np.maximum(s["corotational"], 1e-17), "o-", label="corotational")
    ax.semilogy(s["angle"], np.maximum(s["small_strain"], 1e-17), "s-", label="small-strain kinematics")
    ax.axhline(1e-9, color="r", ls=":", label="1e-9")
    ax.set_xlabel("rigid rotation (°)")
    ax.set_ylabel("max force / working force")
    ax.set_title(f"Rigid rotation of a random block: {r['error']:.1e}")
    ax.legend()


@plot("wave.free_surface")
def _(r, ax):
    s = r["series"]
    ax.semilogy(s["step"], s["stress"])
    ax.set_xlabel("step")
    ax.set_ylabel("max |σ| / initial")
    c = s["carried"]
    ax.set_title(f"Free block released from uniform strain; half-block resultant cons. {c[0]:.3f}, paper {c[1]:.3f}", fontsize=8)


@plot("wave.hourglass")
def _(r, ax):
    s = r["series"]
    ax.plot(np.linspace(0, 1e6, len(s["with"])), s["with"], label="α = 0.1, 1e6 steps")
    ax.plot(np.linspace(0, 1e5, len(s["without"])), s["without"], label="α = 0, 1e5 steps")
    ax.set_xlabel("step")
    ax.set_ylabel("largest displacement per window (m)")
    w = s["omega_ratio"]
    ax.set_title(f"Noisy block: growth {r['measured']:.2f}; checkerboard ω/ω_max: corrected {w[0]:.0e}, cell {w[1]:.2f}, cell + α {w[2]:.2f}", fontsize=8)
    ax.legend()


@plot("wave.speeds")
def _(r, ax):
    s = r["series"]
    nus = [0.0, 0.25, 0.33, 0.45]
    ratio = np.asarray(s["speed_ratio"])
    for p, packing in enumerate(["hexagonal", "random"]):
        for c, wave in enumerate(["P", "S"]):
            ax.plot(nus, ratio[p * 8 + c :: 2][:4], "o-" if p == 0 else "s--", label=f"{wave}, {packing}")
    ax.axhspan(0.99, 1.01, color="g", alpha=0.15, label="±1 %")
    ax.set_xlabel("Poisson's ratio ν")
    ax.set_ylabel("measured / theoretical speed")
    ax.set_title(f"Wave speeds: worst error {r['error']:.1%}")
    ax.legend(fontsize=7)


@plot("wave.fracture")
def _(r, ax):
    s = r["series"]
    ax.plot(np.asarray(s["time"]), np.asarray(s["stress"]) / 1e3, label="mean σ_xx, principal-stress criterion")
    ax.plot(np.asarray(s["time_stress_criterion"]), np.asarray(s["stress_stress_criterion"]) / 1e3, "-.", label="mean σ_xx, normal stress on the face")
    ax.plot(np.asarray(s["time_strain_criterion"]), np.asarray(s["stress_strain_criterion"]) / 1e3, "--", label="mean σ_xx, link strain")
    ax.axhline(90.0, color="k", ls=":", label="0.9 f_t (notch)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("kPa")
    ax2 = ax.twinx()
    ax2.plot(np.asarray(s["time"]), s["broken"], "r", lw=0.8, label="broken links (principal)")
    ax2.plot(np.asarray(s["time_stress_criterion"]), s["broken_stress_criterion"], "r-.", lw=0.8, label="broken links (normal stress)")
    ax2.set_ylabel("broken links", color="r")
    broken, at_notch = (int(x) for x in s["broken_at_notch"])
    split = "clean split" if r["passed"] else f"clean split not met: {at_notch} of {broken} breaks at the notch"
    ax.set_title(f"Notched block pulled apart: peak {r['measured'] / 9e4:.4f} × 0.9 f_t; {split}", fontsize=8)
    ax.legend(fontsize=7, loc="upper left")


@plot("wave.softening")
def _(r, ax):
    s = r["series"]
    for lattice, style in (("square", "-"), ("hexagonal", "--")):
        for d in s[f"size_{lattice}"]:
            key = f"{lattice}_d{d}"
            # The right edge moves at 5 mm/s.
            ax.plot(5.0 * np.asarray(s[f"time_{key}"]), np.asarray(s[f"stress_{key}"]) / 1e3, style, label=f"{lattice}, d = {d} m")
    # The ligament (half the height) at f_t = 100 kPa softening linearly to δ_c = 2 G_f / f_t = 1.2 mm,
    # in series with the unnotched bulk, 0.64 m at E/(1 − ν²) (mm per kPa).
    bulk = 0.64 / (1e8 / (1 - 0.25**2)) * 1e6
    stress = np.linspace(50.0, 0.0, 100)
    pull = np.concatenate([[0.0], 1.2 * (1.0 - stress / 50.0) + bulk * stress, [2.7]])
    ax.plot(pull, np.concatenate([[0.0], stress, [0.0]]), "k:", lw=1, label="ligament at f_t (1 − δ/δ_c) + elastic bulk")
    ax.set_xlim(0.0, 3.0)
    ax.set_xlabel("pull (mm)")
    ax.set_ylabel("mean σ_xx (kPa)")
    ratios = "; ".join(f"{lattice} " + ", ".join(f"{x:.3f}" for x in s[f"ratio_{lattice}"]) for lattice in ("square", "hexagonal"))
    ax.set_title(f"Notched block, cohesive cracks: dissipated / (G_f × ligament): {ratios}", fontsize=8)
    ax.legend(fontsize=7)


@plot("wave.shear_softening")
def _(r, ax):
    s = r["series"]
    # The upper row moves at 0.1 m/s.
    slip = 100.0 * np.asarray(s["time"])
    ax.plot(slip, s["fracture"], label="booked by the shear cracks")
    ax.plot(slip, s["elastic"], label="stored (continuum, then cracks ½ F s)")
    ax.axhline(s["reference"][0], color="k", ls=":", lw=1, label="G_II × Σ L l between the rows")
    ax.set_xlabel("slip of the upper row (mm)")
    ax.set_ylabel("energy (J per model depth)")
    ax.set_title(f"Two rows sheared to separation: (remainder − release) / (G_II Σ L l) = {r['measured']:.4f}", fontsize=9)
    ax.legend(fontsize=8)


@plot("wave.convergence")
def _(r, ax):
    s = r["series"]
    square, hexagonal, strip = s["orders"]
    ax.loglog(s["square_size"], s["square_error"], "o-", label=f"plate, square lattice (order {square:.2f})")
    ax.loglog(s["hexagonal_size"], s["hexagonal_error"], "s-", label=f"plate, hexagonal lattice (order {hexagonal:.2f})")
    ax.loglog(s["square_size"], s["square_quotient"], "o:", color="C0", alpha=0.5, label="plate, square: Rayleigh quotient of the exact shape")
    ax.loglog(s["strip_size"], s["strip_error"], "^--", color="gray", label=f"P strip, λ = 0.8 m (order {strip:.2f})")
    h = np.asarray(s["square_size"])
    ax.loglog(h, s["square_error"][-1] * (h / h[-1]) ** 2, "k:", label="slope 2")
    ax.set_xlabel("element size d (m)")
    ax.set_ylabel("relative frequency error")
    ax.set_title(f"Lamé mode of a free 1 m square plate: observed order {r['measured']:.2f}")
    ax.legend(fontsize=7)


@plot("wave.interface")
def _(r, ax):
    s = r["series"]
    order = np.argsort(s["x"])
    ax.plot(np.asarray(s["x"])[order], np.asarray(s["u"])[order], ".-", ms=2, label="u / incident amplitude (bottom row)")
    rr, tt, r_ref, t_ref = s["coefficients"]
    ax.axhline(r_ref, color="k", ls=":", label=f"R = {r_ref:.3f} (impedance)")
    ax.axhline(t_ref, color="k", ls="--", label=f"T = {t_ref:.3f} (impedance)")
    ax.axvline(2.0, color="gray", lw=0.8)
    ax.set_xlabel("x (m); interface at 2 m")
    ax.set_ylabel("displacement / incident amplitude")
    ax.set_title(f"Two layers, Z₂/Z₁ = 2: R = {rr:.4f}, T = {tt:.4f} (error {r['error']:.1%})")
    ax.legend(fontsize=7)



@plot("wave.rayleigh")
def _(r, ax):
    t = np.asarray(r["series"]["crossings"])
    ax.plot(np.arange(len(t)), t * 1e3, "o", label="zero crossings of the surface mode")
    period = 0.8 / r["reference"]
    ax.plot(np.arange(len(t)), (t[0] + 0.5 * period * np.arange(len(t))) * 1e3, "k:", label="half periods at the Rayleigh speed")
    ax.set_xlabel("crossing number")
    ax.set_ylabel("time (ms)")
    ax.set_title(f"Standing Rayleigh wave, λ = 0.8 m: speed error {r['error']:.1%}")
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


def _brazilian(r, ax, title):
    """Load and broken links against the platen closure, and the crack map inset."""
    s = r["series"]
    ax.figure.set_size_inches(9, 4.2)
    ax.plot(s["displacement"] * 1e3, s["load"] / 1e3, label="load P")
    ax.set_xlabel("platen closure (mm)")
    ax.set_ylabel("load P (kN per m depth)")
    twin = ax.twinx()
    twin.plot(s["displacement"] * 1e3, s["cracks"], "r", lw=1, label="broken links")
    twin.set_ylabel("broken links", color="r")
    ax.set_title(title)
    ax.set_xlim(0, 1.9 * s["displacement"].max() * 1e3)
    inset = ax.inset_axes([0.52, 0.02, 0.47, 0.96])
    inset.plot(s["element_x"], s["element_z"], ".", color="0.75", ms=2)
    m = s["crack_mode"]
    inset.plot(s["crack_x"][m == 1], s["crack_z"][m == 1], ".", color="tab:red", ms=3, label="tension")
    inset.plot(s["crack_x"][m == 2], s["crack_z"][m == 2], ".", color="tab:blue", ms=3, label="shear")
    inset.set_aspect("equal")
    inset.set_axis_off()
    inset.legend(fontsize=7, loc="lower right")


@plot("pore.brazilian")
def _(r, ax):
    _brazilian(r, ax, f"σ_t,macro = 2P/πD = {r['measured'] / 1e6:.2f} MPa, link σ_t = {r['reference'] / 1e6:.2f} MPa")


@plot("wave.brazilian")
def _(r, ax):
    _brazilian(r, ax, f"Elastic-wave disc: the split starts at 2P/(πDl) = {r['measured']:.3f} f_t")
    s = r["series"]
    # P at which the line-load formula puts f_t at the centre, and the load that formula infers
    # from the centre elements' σ_xx (f_t = 1 MPa, R = 0.25 m, l = 1 m).
    line_load = np.pi * 0.25 * 1e6 / 1e3
    ax.axhline(line_load, color="k", ls=":", lw=1, label="2P/(πDl) = f_t")
    # Up to the first crack: after it the centre elements border the crack.
    intact = s["cracks"] == 0
    ax.plot(s["displacement"][intact] * 1e3, s["centre_stress_xx"][intact] * np.pi * 0.25 / 1e3, "--", lw=1, label="π R l σ_xx at the centre (until the first crack)")
    ax.plot(s["displacement_softening"] * 1e3, s["load_softening"] / 1e3, lw=1, label="load P, softening (G_f = 20 J/m²)")
    ax.legend(fontsize=7, loc="upper left")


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


@plot("rc.bond_pullout")
def _(r, ax):
    s = r["series"]
    ax.plot(s["slip_mm"], s["closed_form_kN"], "k-", lw=2, label="closed form √(2 E A p ∫τ ds)")
    ax.plot(s["slip_mm"], s["load_kN"], "o", ms=3, label="exdem: bar nodes + MC2010 bond")
    ax.set_xlabel("loaded-end slip (mm)")
    ax.set_ylabel("pull-out load (kN)")
    ax.legend()
    ax.set_title(f"Bond pull-out: largest error {r['error'] * 100:.2f} % of the peak")


def _column(r, ax, label):
    s = r["series"]
    ax.plot(s["top_mm"], s["load_kN"], "-", label="exdem pushover (elastic-wave law, embedded bars)")
    ax.axhline(r["reference"] / 1e3, color="k", ls="--", label="M_n/L, fibre section (ε_top = 0.0035)")
    ax.axhspan(0.85 * r["reference"] / 1e3, 1.15 * r["reference"] / 1e3, color="0.9", label="±15 %")
    ax.set_xlabel("top displacement (mm)")
    ax.set_ylabel("base moment / L (kN)")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(f"RC cantilever, {label}: peak {r['measured'] / 1e3:.1f} kN vs {r['reference'] / 1e3:.1f} kN ({r['error'] * 100:.1f} %)", fontsize=9)


@plot("rc.column_pushover")
def _(r, ax):
    _column(r, ax, "N = 0")


@plot("rc.column_pushover_axial")
def _(r, ax):
    _column(r, ax, "N = 0.1 f_c A_g")


def _portal_elastic(r, ax, what, unit, scale):
    s = r["series"]
    ax.plot(s["fe_cell_m"] * 1e3, s["fe"] * scale, "o-", label="plane-stress finite elements (9-node)")
    ax.axhline(s["model"][0] * scale, color="C1", label="exdem, linearised model")
    ref = r["reference"] * scale
    ax.axhspan(ref * (1 - r["tolerance"]), ref * (1 + r["tolerance"]), color="0.92", label=f"±{r['tolerance'] * 100:.0f} % of the finest")
    ax.set_xlabel("finite-element cell size (mm)")
    ax.set_ylabel(f"{what} ({unit})")
    ax.legend(fontsize=8)
    ax.set_title(f"RC portal frame, {what}: exdem {r['error'] * 100:+.2f} % from the finite elements", fontsize=9)


@plot("rc.portal_stiffness")
def _(r, ax):
    _portal_elastic(r, ax, "lateral stiffness", "MN/m", 1e-6)


@plot("rc.portal_period")
def _(r, ax):
    _portal_elastic(r, ax, "first period", "s", 1.0)


@plot("rc.portal_pushover")
def _(r, ax):
    s = r["series"]
    ax.plot(s["drift_percent"], s["base_shear_kN"], color="0.75", lw=0.8, label="sampled")
    ax.plot(s["drift_percent"], s["running_mean_kN"], lw=1.5, label="running mean (±6 samples)")
    ax.axhline(r["reference"] / 1e3, color="k", ls="--", lw=1, label="sway mechanism 4 M_n/h")
    ax.axhspan(0.85 * r["reference"] / 1e3, 1.15 * r["reference"] / 1e3, color="0.92", label="±15 %")
    ax.set_xlabel("drift (% of the column height to the beam axis)")
    ax.set_ylabel("base shear (kN)")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"RC portal frame pushover: peak {r['measured'] / 1e3:.0f} kN, {(r['measured'] / r['reference'] - 1) * 100:+.1f} % from the mechanism", fontsize=9)


@plot("seismic.ssi_linear")
def _(r, ax):
    s = r["series"]
    ax.plot(s["time"], s["beam_fe"], color="k", lw=1.2, label="plane-strain finite elements")
    ax.plot(s["time"], s["beam_model"], color="C1", lw=0.9, ls="--", label="exdem")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("beam acceleration (m/s²)")
    ax.legend(fontsize=8)
    ax.set_title(f"Frame on a layered deposit, Ricker base: sway {r['measured']:.2f} Hz vs {r['reference']:.2f} Hz", fontsize=9)


@plot("rc.mesh_objectivity")
def _(r, ax):
    s = r["series"]
    ax.plot(s["rows"], s["peak_kN"], "o-")
    ax.axhspan(0.9 * r["reference"] / 1e3, 1.1 * r["reference"] / 1e3, color="0.9", label="±10 % of the mean")
    ax.set_xlabel("element rows across the section")
    ax.set_ylabel("peak base shear (kN)")
    ax.legend()
    ax.set_title(f"RC cantilever, N = 0: spread {r['error'] * 100:.1f} % about the mean")


@plot("rc.cyclic_column")
def _(r, ax):
    s = r["series"]
    ax.plot(s["top_mm"], s["load_kN"], "-", lw=0.8)
    ax.set_xlabel("top displacement (mm)")
    ax.set_ylabel("base shear (kN)")
    ax.set_title(f"Cyclic column to ±4 % drift: books close to {r['error'] * 100:.2f} %", fontsize=9)


def table(results):
    rows = ["| id | measures | reference | measured | error | tolerance | result |", "|---|---|---|---|---|---|---|"]
    for r in results:
        # A bar inside a cell (|x|) would end it.
        measures = r["measures"].replace("|", "\\|")
        rows.append(
            f"| `{r['id']}` | {measures} | {r['reference']:.6g} | {r['measured']:.6g} | {r['error']:.2e} | "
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
