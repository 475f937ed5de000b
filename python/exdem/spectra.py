"""Response spectra, Fourier amplitude spectra, Konno–Ohmachi smoothing and transfer functions.

Response spectra: a linear single-degree-of-freedom oscillator of natural period T and damping
ratio ζ under the ground acceleration a_g(t),

    ü + 2ζω u̇ + ω² u = −a_g(t),    ω = 2π/T,

is integrated with the exact recurrence for a ground acceleration that is linear between samples
(Nigam & Jennings 1969): over one step h the state z = (u, u̇) obeys

    z_{n+1} = Φ z_n + Γ₀ a_n + Γ₁ a_{n+1},

with Φ = e^{Fh}, F = [[0, 1], [−ω², −2ζω]]. Φ, Γ₀ and Γ₁ are read off the exponential of the
4×4 augmented matrix (state, constant input, ramp input), which is the Nigam–Jennings closed form
evaluated without transcribing it, and holds for any ζ (also ζ ≥ 1) and any ωh. The recurrence
is exact for piecewise-linear excitation, so no sub-stepping is needed at short periods: its only
approximation is the piecewise-linear reading of the record, and the peaks are taken at the
samples. The oscillator starts at rest at the first sample (z₀ = 0).

Reported per period: SD = max|u|, PSV = ω SD, PSA = ω² SD, and SA = max|ü + a_g| (the true
absolute acceleration, ω² u + 2ζω u̇ in magnitude).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

DEFAULT_PERIODS = np.geomspace(0.02, 5.0, 100)


def _check_record(acceleration, dt) -> np.ndarray:
    a = np.asarray(acceleration, dtype=float)
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"acceleration must be a 1-D array of at least 2 samples, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("acceleration contains NaN or infinite values")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt}: the time step must be positive")
    return a


def _check_periods(periods) -> np.ndarray:
    periods = np.atleast_1d(np.asarray(periods, dtype=float))
    bad = ~((periods > 0) & np.isfinite(periods))
    if np.any(bad):
        raise ValueError(f"period = {periods[bad][0]}: oscillator periods must be positive")
    return periods


def expm_small(m: np.ndarray) -> np.ndarray:
    """Matrix exponential of a stack of small matrices (n, k, k): scaling and squaring with a
    degree-16 Taylor polynomial (truncation < 1e-25 after scaling to norm ≤ 1/4). Written with
    einsum rather than scipy's expm, whose BLAS calls stall for seconds on a loaded machine
    with threaded BLAS."""
    m = np.asarray(m, dtype=float)
    norm = np.max(np.sum(np.abs(m), axis=-1), axis=-1)
    squarings = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / 0.25))).astype(int)
    a = m / (2.0 ** squarings)[:, None, None]
    eye = np.broadcast_to(np.eye(m.shape[-1]), m.shape)
    e = eye.copy()
    for k in range(16, 0, -1):
        e = eye + np.einsum("nij,njk->nik", a, e) / k
    for step in range(int(squarings.max(initial=0))):
        more = squarings > step
        e[more] = np.einsum("nij,njk->nik", e[more], e[more])
    return e


def sdof_recurrence(periods, damping: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, Γ₀, Γ₁) of the exact step z_{n+1} = Φ z_n + Γ₀ a_n + Γ₁ a_{n+1} (z = (u, u̇)), one per
    period: shapes (n, 2, 2), (n, 2), (n, 2)."""
    periods = _check_periods(periods)
    if not (damping >= 0 and np.isfinite(damping)):
        raise ValueError(f"damping = {damping}: must be zero or positive")
    w = 2 * np.pi / periods
    # Augmented state (u, u̇, g, r): g is the ground acceleration over the step, ġ = r/h with r
    # its increment a_{n+1} − a_n held constant, so g(t) = a_n + r t/h.
    aug = np.zeros((periods.size, 4, 4))
    aug[:, 0, 1] = 1.0
    aug[:, 1, 0] = -w * w
    aug[:, 1, 1] = -2 * damping * w
    aug[:, 1, 2] = -1.0
    aug[:, 2, 3] = 1.0 / dt
    ex = expm_small(aug * dt)
    phi = ex[:, :2, :2]
    g_const = ex[:, :2, 2]  # response to a_g ≡ 1 over the step
    g_ramp = ex[:, :2, 3]  # response to a_g = t/h over the step
    return phi, g_const - g_ramp, g_ramp


def _responses(a: np.ndarray, dt: float, periods, damping: float):
    """Yield (u, u̇) at every sample for each period (from rest)."""
    phis, g0s, g1s = sdof_recurrence(periods, damping, dt)
    for phi, g0, g1 in zip(phis, g0s, g1s):
        # The state recurrence as second-order IIR filters (one per input sample of the step),
        # run by lfilter: w_n = z_{n+1} = Φ w_{n−1} + Γ₀ a_n + Γ₁ a_{n+1}, w_{−1} = 0.
        den = [1.0, -np.trace(phi), np.linalg.det(phi)]
        adj = np.array([[-phi[1, 1], phi[0, 1]], [phi[1, 0], -phi[0, 0]]])  # z⁻¹ terms of adj(I − Φz⁻¹)
        out = np.zeros((2, a.size))
        for row in (0, 1):
            out[row, 1:] = lfilter([g0[row], adj[row] @ g0], den, a[:-1]) + lfilter([g1[row], adj[row] @ g1], den, a[1:])
        yield out[0], out[1]


def sdof_response(acceleration, dt: float, period: float, damping: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Relative displacement u and velocity u̇ of the oscillator at every sample (u₀ = u̇₀ = 0)."""
    a = _check_record(acceleration, dt)
    return next(_responses(a, dt, [period], damping))


@dataclass(frozen=True)
class ResponseSpectrum:
    """Peak oscillator responses: periods (s); sd (m), psv (m/s), psa and sa (m/s²)."""

    periods: np.ndarray
    damping: float
    sd: np.ndarray
    psv: np.ndarray
    psa: np.ndarray
    sa: np.ndarray


def response_spectrum(acceleration, dt: float, periods=DEFAULT_PERIODS, damping: float = 0.05) -> ResponseSpectrum:
    """5 %-damped (by default) response spectrum of a ground acceleration record (m/s²)."""
    a = _check_record(acceleration, dt)
    periods = _check_periods(periods)
    w = 2 * np.pi / periods
    sd, sa = np.empty(periods.size), np.empty(periods.size)
    for k, (u, v) in enumerate(_responses(a, dt, periods, damping)):
        sd[k] = np.max(np.abs(u))
        sa[k] = np.max(np.abs(w[k] ** 2 * u + 2 * damping * w[k] * v))
    return ResponseSpectrum(periods, damping, sd, w * sd, w * w * sd, sa)


def fourier_amplitude(acceleration, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Fourier amplitude spectrum |X(f)| = |Σ a_n e^{−2πi f n dt}| dt (m/s for m/s²).

    Frequencies are k/(N dt), k = 0 … N/2 (no padding, no taper).
    """
    a = _check_record(acceleration, dt)
    return np.fft.rfftfreq(a.size, dt), np.abs(np.fft.rfft(a)) * dt


def konno_ohmachi(freq, amplitude, b: float = 40.0, centre=None) -> np.ndarray:
    """Konno–Ohmachi (1998) smoothing of a spectrum, evaluated at ``centre`` (default: ``freq``).

    Window W(f, f_c) = [sin(b log₁₀(f/f_c)) / (b log₁₀(f/f_c))]⁴, W(f_c, f_c) = 1, W(0, ·) = 0;
    the smoothed value is Σ W A / Σ W over all frequencies (the full window, not truncated).
    A centre frequency of zero keeps the amplitude at zero frequency.
    """
    f = np.asarray(freq, dtype=float)
    amp = np.asarray(amplitude, dtype=float)
    if f.shape != amp.shape or f.ndim != 1:
        raise ValueError(f"freq and amplitude must be 1-D arrays of one length, got {f.shape} and {amp.shape}")
    if not b > 0:
        raise ValueError(f"b = {b}: the Konno–Ohmachi bandwidth coefficient must be positive")
    fc = f if centre is None else np.atleast_1d(np.asarray(centre, dtype=float))
    out = np.empty(fc.size)
    positive = f > 0
    fp, ap = f[positive], amp[positive]
    chunk = max(1, 2_000_000 // max(fp.size, 1))
    for start in range(0, fc.size, chunk):
        c = fc[start : start + chunk, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = b * np.log10(fp[None, :] / c)
            w = np.where(x == 0, 1.0, (np.sin(x) / x) ** 4)
        w[~np.isfinite(w)] = 0.0
        total = w.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[start : start + chunk] = (w @ ap) / total
    zero = fc == 0
    if np.any(zero):
        out[zero] = amp[f == 0][0] if np.any(f == 0) else 0.0
    return out


def transfer_function(surface, base, dt: float, b: float = 40.0, centre=None) -> tuple[np.ndarray, np.ndarray]:
    """Surface/base transfer function: the ratio of the Konno–Ohmachi-smoothed Fourier amplitude
    spectra of two acceleration records of one length and step, |S|_KO / |B|_KO (each spectrum
    smoothed first, then divided), at ``centre`` frequencies (default: the FFT frequencies but
    zero)."""
    s = _check_record(surface, dt)
    r = _check_record(base, dt)
    if s.size != r.size:
        raise ValueError(f"surface and base records differ in length ({s.size} and {r.size} samples)")
    f, fs = fourier_amplitude(s, dt)
    _, fb = fourier_amplitude(r, dt)
    fc = f[1:] if centre is None else np.atleast_1d(np.asarray(centre, dtype=float))
    return fc, konno_ohmachi(f, fs, b, fc) / konno_ohmachi(f, fb, b, fc)


def layered_transfer(freqs, layers, alpha: float = 0.0, beta: float = 0.0) -> np.ndarray:
    """|surface / base| of vertically propagating S waves in horizontal layers over the base, for
    a motion given *within* the base (at the bottom of the last layer): the closed form of a 1-D
    layered column with Rayleigh damping (−αρu̇ on absolute velocity, G(1 + β∂t)).

    ``layers``: (thickness m, V_s m/s, ρ kg/m³) from the surface down. Each layer carries the
    state (u, τ) from its top to its bottom by [[cos kh, −sin kh/(G*k)], [G*k sin kh, cos kh]] with
    G* = G(1 + iωβ) and k² = ρ(ω² − iωα)/G*; at the free surface τ = 0.
    """
    freqs = np.asarray(freqs, dtype=float)
    w = 2 * np.pi * freqs
    u = np.ones_like(w, dtype=complex)
    tau = np.zeros_like(w, dtype=complex)
    for h, vs, rho in layers:
        g = rho * vs * vs * (1 + 1j * w * beta)
        k = np.sqrt(rho * (w * w - 1j * w * alpha) / g)
        c, s = np.cos(k * h), np.sin(k * h)
        gk = g * k
        with np.errstate(invalid="ignore", divide="ignore"):
            u, tau = c * u - np.where(gk != 0, s / gk, h / g) * tau, gk * s * u + c * tau
    return np.abs(1.0 / u)
