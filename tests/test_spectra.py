"""SDOF response spectra, Fourier spectra, Konno–Ohmachi smoothing and transfer functions,
against closed forms and independent implementations (scipy's ODE solver, eqsig, obspy)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from exdem import spectra


def step_response(t, period, zeta):
    """Closed-form relative displacement under a unit step of ground acceleration from rest."""
    w = 2 * np.pi / period
    wd = w * np.sqrt(1 - zeta**2)
    return -(1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))) / w**2


@pytest.mark.parametrize("period,zeta,dt", [(0.5, 0.05, 0.01), (0.05, 0.02, 0.01), (3.0, 0.3, 0.02), (0.01, 0.05, 0.01)])
def test_step_response_matches_closed_form(period, zeta, dt):
    t = np.arange(800) * dt
    u, _ = spectra.sdof_response(np.ones(t.size), dt, period, zeta)
    exact = step_response(t, period, zeta)
    assert np.max(np.abs(u - exact)) <= 1e-10 * np.max(np.abs(exact))


def test_undamped_step_peak_is_twice_static():
    dt, period = 0.001, 0.2
    s = spectra.response_spectrum(np.ones(2000), dt, [period], damping=0.0)
    w = 2 * np.pi / period
    assert s.sd[0] == pytest.approx(2 / w**2, rel=1e-6)
    assert s.psa[0] == pytest.approx(2.0, rel=1e-6)


def test_piecewise_linear_record_matches_ode_solver():
    """Random samples, read as piecewise linear, integrated by scipy's RK45 at tight tolerance."""
    rng = np.random.default_rng(3)
    dt, period, zeta = 0.02, 0.3, 0.05
    a = rng.normal(size=150)
    t = np.arange(a.size) * dt
    w = 2 * np.pi / period

    def rhs(time, z):
        return [z[1], -w * w * z[0] - 2 * zeta * w * z[1] - np.interp(time, t, a)]

    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-13, max_step=dt / 8)
    u, v = spectra.sdof_response(a, dt, period, zeta)
    assert np.max(np.abs(u - sol.y[0])) <= 1e-7 * np.max(np.abs(u))
    assert np.max(np.abs(v - sol.y[1])) <= 1e-7 * np.max(np.abs(v))


def test_short_period_psa_tends_to_pga():
    rng = np.random.default_rng(4)
    a = np.convolve(rng.normal(size=3000), np.ones(20) / 20, mode="same")  # smooth at the 0.01 s step
    s = spectra.response_spectrum(a, 0.01, [0.005])
    assert s.psa[0] == pytest.approx(np.max(np.abs(a)), rel=1e-2)
    assert s.sa[0] == pytest.approx(np.max(np.abs(a)), rel=1e-2)


def test_against_eqsig_on_a_fema_record():
    import eqsig  # noqa: F401  (test-only reference: a missing package fails, never skips)

    from exdem import motion
    from exdem.seismic_cases import eqsig_psa

    m = motion.fema_p695(1111, "a")
    periods = np.geomspace(0.02, 5, 12)
    ours = spectra.response_spectrum(m.acceleration, m.dt, periods).psa
    assert np.max(np.abs(ours / eqsig_psa(m.acceleration, m.dt, periods) - 1)) < 1e-6


def test_fourier_amplitude_of_a_sine():
    dt, n, amp = 0.01, 1000, 3.0
    k = 37
    t = np.arange(n) * dt
    f, fas = spectra.fourier_amplitude(amp * np.sin(2 * np.pi * k / (n * dt) * t), dt)
    assert f[k] == pytest.approx(k / (n * dt))
    assert fas[k] == pytest.approx(amp * n * dt / 2, rel=1e-12)
    assert np.max(np.delete(fas, k)) < 1e-9 * fas[k]


def test_konno_ohmachi_window_and_constant():
    f = np.linspace(0, 50, 2001)
    assert np.allclose(spectra.konno_ohmachi(f, np.full(f.size, 2.5))[1:], 2.5, rtol=1e-12)
    # A spike at f0 smoothed at f0·10^(π/b) (the window's first zero) gives zero.
    b, k0 = 40.0, 400
    spike = np.zeros(f.size)
    spike[k0] = 1.0
    first_zero = f[k0] / 10 ** (np.pi / b)
    assert abs(spectra.konno_ohmachi(f, spike, b, [first_zero])[0]) < 1e-12


def test_konno_ohmachi_against_obspy():
    from obspy.signal.konnoohmachismoothing import konno_ohmachi_smoothing

    rng = np.random.default_rng(8)
    f = np.linspace(0, 50, 1025)
    amp = np.abs(rng.normal(size=f.size)) + 0.1
    theirs = konno_ohmachi_smoothing(amp, f, bandwidth=40, normalize=True)
    ours = spectra.konno_ohmachi(f, amp, 40)
    assert np.max(np.abs(ours[1:] / theirs[1:] - 1)) < 1e-9


def test_transfer_function_of_a_known_filter():
    """surface[n] = base[n] + 0.5 base[n−1]: |H(f)| = |1 + 0.5 e^{−2πi f dt}|, smooth, so the ratio of
    smoothed spectra follows it."""
    rng = np.random.default_rng(2)
    dt, n = 0.01, 4096
    base = np.zeros(n)
    base[: n - 200] = rng.normal(size=n - 200)
    surface = base + 0.5 * np.concatenate([[0.0], base[:-1]])
    f, tf = spectra.transfer_function(surface, base, dt, centre=np.geomspace(0.5, 40, 50))
    exact = np.abs(1 + 0.5 * np.exp(-2j * np.pi * f * dt))
    assert np.max(np.abs(tf / exact - 1)) < 1e-2
    f2, ratio = spectra.transfer_function(2 * base, base, dt)
    assert np.allclose(ratio, 2.0, rtol=1e-12)
    assert f2[0] > 0


def test_bad_input_is_an_error():
    with pytest.raises(ValueError, match="period"):
        spectra.response_spectrum(np.ones(10), 0.01, [0.0])
    with pytest.raises(ValueError, match="NaN"):
        spectra.response_spectrum(np.array([0.0, np.nan, 1.0]), 0.01)
    with pytest.raises(ValueError, match="dt"):
        spectra.fourier_amplitude(np.ones(10), -1.0)


def test_recurrence_matrices_match_scipy_expm():
    """The oscillator's augmented exponential by expm_small against scipy's expm, compared in
    coordinates (u, u̇/ω) so both rows are of one size."""
    from scipy.linalg import expm

    for dt in (0.001, 0.02):
        for zeta in (0.0, 0.05, 1.0, 2.0):
            periods = np.geomspace(0.005, 20, 8)
            phi, g0, g1 = spectra.sdof_recurrence(periods, zeta, dt)
            for k, t in enumerate(periods):
                w = 2 * np.pi / t
                m = np.array([[0, 1, 0, 0], [-w * w, -2 * zeta * w, -1, 0], [0, 0, 0, 1 / dt], [0, 0, 0, 0]]) * dt
                e = expm(m)
                s = np.diag([1.0, 1.0 / w])
                ours = np.column_stack([s @ phi[k] @ np.linalg.inv(s), s @ g0[k] * w * w, s @ g1[k] * w * w])
                ref = np.column_stack([s @ e[:2, :2] @ np.linalg.inv(s), s @ (e[:2, 2] - e[:2, 3]) * w * w, s @ e[:2, 3] * w * w])
                assert np.max(np.abs(ours - ref)) <= 1e-11 * max(1.0, np.abs(ref).max()), (dt, zeta, t)


def test_layered_transfer_of_one_layer_is_the_closed_form_and_layers_stack():
    from exdem.spectra import layered_transfer

    f = np.linspace(0.1, 14.0, 300)
    h, vs, rho = 20.0, 200.0, 1800.0
    alpha, beta = 1.309, 1.06e-3
    w = 2 * np.pi * f
    k = np.sqrt(rho * (w * w - 1j * w * alpha) / (rho * vs * vs * (1 + 1j * w * beta)))
    np.testing.assert_allclose(layered_transfer(f, [(h, vs, rho)], alpha, beta), np.abs(1 / np.cos(k * h)), rtol=1e-12)
    # Two identical layers of half the thickness are the same column.
    np.testing.assert_allclose(layered_transfer(f, [(h / 2, vs, rho)] * 2, alpha, beta), layered_transfer(f, [(h, vs, rho)], alpha, beta), rtol=1e-10)
    # A soft layer over a stiff one resonates between the all-soft column (V_s/4H) and the soft layer on rigid ground.
    fine = np.linspace(0.5, 5.0, 4000)
    two = layered_transfer(fine, [(6.0, 150.0, 1800.0), (9.0, 300.0, 2000.0)], 1e-4, 0.0)
    f1 = fine[np.argmax(two)]
    assert 150 / (4 * 15) < f1 < 150 / (4 * 6)
