"""The finite-element reference of the portal-frame cases (exdem.plane_fe) against closed forms."""

import numpy as np
import pytest

from exdem import plane_fe as fe

E, NU, T, RHO = 2.5e10, 0.2, 0.5, 2400.0
LENGTH, DEPTH = 4.0, 0.5


def _cantilever(cell):
    mesh = fe.rectangles_mesh([(0, -DEPTH / 2, LENGTH, DEPTH / 2)], cell)
    k, m = fe.continuum(mesh, E, NU, T, RHO)
    return mesh, k, m, fe.free_dofs(mesh, lambda x, z: x < 1e-9)


@pytest.mark.parametrize("cell", [0.1, 0.05])
def test_cantilever_tip_deflection_and_period(cell):
    mesh, k, m, free = _cantilever(cell)
    tip = np.flatnonzero(np.abs(mesh.nodes[:, 0] - LENGTH) < 1e-9)
    force = np.zeros(k.shape[0])
    force[2 * tip + 1] = 1e5 / len(tip)
    u = fe.static(k, force, free)
    inertia, shear_modulus = T * DEPTH**3 / 12, E / (2 * (1 + NU))
    # Timoshenko: bending plus shear (k = 5/6) deflection.
    timoshenko = 1e5 * LENGTH**3 / (3 * E * inertia) + 1e5 * LENGTH / (5 / 6 * shear_modulus * T * DEPTH)
    assert u[2 * tip + 1].mean() == pytest.approx(timoshenko, rel=3e-3)
    # Euler–Bernoulli first period; shear and rotary inertia lengthen it by about 1 % at L/d = 8.
    euler = 2 * np.pi / (1.8751**2 * np.sqrt(E * inertia / (RHO * T * DEPTH * LENGTH**4)))
    period = fe.periods(k, m, free, 1)[0]
    assert 1.0 < period / euler < 1.02


def test_bar_adds_its_axial_stiffness_and_mass():
    mesh = fe.rectangles_mesh([(0, 0, 2.0, 0.2)], 0.05, z_lines=(0.05,))
    k, m = fe.continuum(mesh, E, NU, T, RHO)
    kb, mb = fe.bar(mesh, [0, 0.05], [2.0, 0.05], 2e11, 1e-3, 7850)
    k, m = k + kb, m + mb
    x, z = mesh.nodes[:, 0], mesh.nodes[:, 1]
    # Uniaxial stress: u_x = ε x, u_z = −ν ε z is exact (the bar is one-dimensional along x), so
    # K u has no interior residual and the end's forces sum to (E A_c + E_s A_s) ε.
    strain = 1e-4
    u = np.zeros(k.shape[0])
    u[0::2], u[1::2] = strain * x, -NU * strain * z
    f = k @ u
    end = np.abs(x - 2.0) < 1e-9
    interior = (x > 1e-9) & ~end
    assert np.abs(f[0::2][interior]).max() < 1e-9 * np.abs(f).max()
    assert f[0::2][end].sum() == pytest.approx((E * 0.2 * T + 2e11 * 1e-3) * strain, rel=1e-9)
    assert m.sum() / 2 == pytest.approx(RHO * 2.0 * 0.2 * T + 7850 * 1e-3 * 2.0, rel=1e-12)


def test_bar_off_the_grid_is_refused():
    mesh = fe.rectangles_mesh([(0, 0, 1.0, 0.2)], 0.05)
    with pytest.raises(ValueError, match="grid line"):
        fe.bar(mesh, [0, 0.03], [1.0, 0.04], 2e11, 1e-3, 7850)


def test_tied_sides_make_a_shear_layer():
    # A layer held at its base, tied side to side, under a uniform body force in x: the 1-D shear
    # solution u(z) = (ρ b / G)(H z − z²/2) is quadratic, which 9-node cells represent exactly.
    height, width, b = 4.0, 3.0, 9.81
    mesh = fe.rectangles_mesh([(0, 0, width, height)], 0.5)
    k, m = fe.continuum(mesh, E, NU, 1.0, RHO, plane="strain")
    p = fe.tie_sides(mesh, 0.0, width)
    kr, mr = p.T @ k @ p, p.T @ m @ p
    held = (p.T @ np.repeat((mesh.nodes[:, 1] < 1e-9).astype(float), 2)) > 0
    unit_x = np.zeros(kr.shape[0])
    unit_x[0::2] = 1.0
    u = p @ fe.static(kr, b * (mr @ unit_x), np.flatnonzero(~held))
    z = mesh.nodes[:, 1]
    shear_modulus = E / (2 * (1 + NU))
    exact = RHO * b / shear_modulus * (height * z - z**2 / 2)
    assert np.abs(u[0::2] - exact).max() < 1e-9 * exact.max()
    assert np.abs(u[1::2]).max() < 1e-9 * exact.max()


def test_newmark_step_load_overshoots_to_twice_the_static_deflection():
    mesh, k, m, free = _cantilever(0.1)
    tip = np.flatnonzero(np.abs(mesh.nodes[:, 0] - LENGTH) < 1e-9)
    load = np.zeros(k.shape[0])
    load[2 * tip + 1] = 1e5 / len(tip)
    record = np.zeros((1, len(free)))
    record[0, np.searchsorted(free, 2 * tip + 1)] = 1.0 / len(tip)
    static = record @ fe.static(k, load, free)[free]
    period = fe.periods(k, m, free, 1)[0]
    dt = period / 200
    u, v, a = fe.newmark(k[free][:, free], m[free][:, free], load[free], np.ones(int(1.2 * period / dt)), dt, record)
    # Undamped, from rest: the first mode swings to twice the static deflection (higher modes
    # add a little) and is back near zero after one period.
    assert u[:, 0].max() == pytest.approx(2 * static[0], rel=0.03)
    assert abs(u[200, 0]) < 0.05 * static[0]
