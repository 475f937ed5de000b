//! Dynamics of the elastic-wave interaction: odd–even (hourglass) modes and wave speeds.

use std::f64::consts::PI;

use super::wave::{block, material, xorshift, Packing};
use super::{relative, result, Case, CaseResult};
use crate::boundary::{BoundaryCondition, Prescription};
use crate::error::Result;
use crate::laws::elastic_wave::{ElasticWave, ElasticWaveParams, Gradient, DEFAULT_HOURGLASS};
use crate::laws::pore_springs::{calibrate, ElasticConstants};
use crate::laws::Breakage;
use crate::material::Plane;
use crate::laws::{Dofs, Interaction};
use crate::geom::{scale, sub, Vec2};
use crate::model::{dof, Model};
use crate::simulation::Simulation;

pub fn cases() -> Vec<Case> {
    vec![
        Case { id: "wave.hourglass", run: hourglass },
        Case { id: "wave.speeds", run: speeds },
        Case { id: "wave.convergence", run: convergence },
        Case { id: "wave.interface", run: interface },
        Case { id: "wave.rayleigh", run: rayleigh },
    ]
}

fn simulation(model: Model, params: ElasticWaveParams, conditions: Vec<BoundaryCondition>, safety: f64) -> Result<Simulation> {
    let laws: Vec<Box<dyn Interaction>> = vec![Box::new(ElasticWave::new(&model, params))];
    let mut sim = Simulation::new(model, laws, conditions, [0.0, 0.0], 1.0)?;
    let crit = sim.critical_step();
    sim.dt = safety * crit.dt_critical;
    Ok(sim)
}

fn hold(name: &str, elements: Vec<u32>, dofs: u8) -> BoundaryCondition {
    BoundaryCondition { group: name.into(), elements, dofs, prescription: Prescription::Fixed }
}

/// ω of the zone-boundary (checkerboard) mode k·a1 = k·a2 = π of a hexagonal lattice, over the
/// interior of a block where the stencil is complete, as a fraction of the block's ω_max.
fn checkerboard_frequency(gradient: Gradient, alpha: f64) -> Result<f64> {
    let r = 0.05;
    let model = block(material(0.3), Packing::Hexagonal, 60.0 * r, 52.0 * r, r, 0)?;
    let e = &model.elements;
    let n = e.len();
    let (x0, z0) = (e.reference[0][0], e.reference[0][1]);
    let mut v = Dofs::zeros(n);
    for i in 0..n {
        let [x, z] = e.reference[i];
        let row = ((z - z0) / (3f64.sqrt() * r)).round() as i64;
        let n1 = ((x - x0 - row as f64 * r) / (2.0 * r)).round() as i64;
        let sign = if (n1 + row).rem_euclid(2) == 0 { 1.0 } else { -1.0 };
        v.translation[i] = [sign * 0.6, sign * 0.8];
    }
    let params = ElasticWaveParams { gradient, hourglass: alpha, corotational: false, ..Default::default() };
    let law = ElasticWave::new(&model, params.clone());
    let mut y = Dofs::zeros(n);
    law.add_stiffness_product(&model, &v, &mut y);
    // Interior: the star and every neighbour's star complete (two rings away from the edge).
    let full = |i: usize| law.stars().slots(i).len() == 6;
    let inner: Vec<usize> = (0..n).filter(|&i| full(i) && law.stars().slots(i).all(|s| full(law.stars().neighbour[s] as usize))).collect();
    let (mut work, mut mass) = (0.0, 0.0);
    for &i in &inner {
        work += v.translation[i][0] * y.translation[i][0] + v.translation[i][1] * y.translation[i][1];
        mass += e.mass[i];
    }
    let mut sim = simulation(model, params, vec![], 1.0)?;
    Ok((work / mass).max(0.0).sqrt() / sim.critical_step().omega_power)
}

fn hourglass() -> Result<CaseResult> {
    let r = 0.05;
    let model = block(material(0.3), Packing::Hexagonal, 16.0 * r, 14.0 * r, r, 0)?;
    let e = &model.elements;
    let n = e.len();
    let (x0, z0) = (e.reference[0][0], e.reference[0][1]);
    let (xmax, zmax) = e.reference.iter().fold((0.0f64, 0.0f64), |m, p| (m.0.max(p[0]), m.1.max(p[1])));
    let ring: Vec<u32> = (0..n as u32)
        .filter(|&i| {
            let p = e.reference[i as usize];
            p[0] < x0 + 2.5 * r || p[0] > xmax - 2.5 * r || p[1] < z0 + 0.5 * r || p[1] > zmax - 0.5 * r
        })
        .collect();
    let free: Vec<usize> = (0..n).filter(|i| !ring.contains(&(*i as u32))).collect();
    // The one-ring corrected gradient cannot see the checkerboard; the cell gradient's two-ring
    // stencil partly does.
    let w_plain = checkerboard_frequency(Gradient::Corrected, 0.0)?;
    let w_cell = checkerboard_frequency(Gradient::Cell, 0.0)?;
    let w_hg = checkerboard_frequency(Gradient::Cell, DEFAULT_HOURGLASS)?;
    // Noise in the velocity of every free element; track the largest displacement.
    let run = |alpha: f64, steps: usize| -> Result<Vec<f64>> {
        let params = ElasticWaveParams { hourglass: alpha, ..Default::default() };
        let mut sim = simulation(model.clone(), params, vec![hold("ring", ring.clone(), dof::X | dof::Z | dof::ROT)], 0.5)?;
        let mut rnd = xorshift(0x1234_5678_9ABC_DEF1);
        for &i in &free {
            sim.model.elements.velocity[i] = [1e-4 * rnd(), 1e-4 * rnd()];
        }
        let mut amplitude = Vec::new();
        let mut worst: f64 = 0.0;
        for k in 0..steps {
            sim.step()?;
            let e = &sim.model.elements;
            for &i in &free {
                let u = e.displacement(i);
                worst = worst.max(u[0].abs().max(u[1].abs()));
            }
            if (k + 1) % (steps / 100) == 0 {
                amplitude.push(worst);
                worst = 0.0;
            }
        }
        Ok(amplitude)
    };
    let steps = 1_000_000;
    let with = run(0.1, steps)?;
    let without = run(0.0, steps / 10)?;
    let growth = |a: &[f64]| a[a.len() - 10..].iter().cloned().fold(0.0, f64::max) / a[..10].iter().cloned().fold(0.0, f64::max);
    let (g_with, g_without) = (growth(&with), growth(&without));
    Ok(result(
        "wave.hourglass",
        &format!(
            "growth of the largest displacement (last tenth / first tenth) over {steps} steps from a noisy velocity field in a hexagonal block with a fixed outer ring, hourglass α = 0.1 (α = 0: {g_without:.2} over {} steps); checkerboard (k·a1 = k·a2 = π) frequency / ω_max over the interior: corrected gradient, α = 0 {w_plain:.2e} (zero-energy mode); cell gradient α = 0 {w_cell:.3}, α = 0.1 {w_hg:.3}",
            steps / 10,
        ),
        "an undamped linear system with no zero-energy mode stays bounded (energy conservation)",
        1.0,
        g_with,
        // Both halves must hold: the mode is zero-energy without control, and does not grow with it.
        if w_plain < 1e-6 && w_hg > 0.01 { g_with - 1.0 } else { f64::INFINITY },
        1.0,
        vec![("with".into(), with), ("without".into(), without), ("omega_ratio".into(), vec![w_plain, w_cell, w_hg])],
    ))
}

/// ω from the zero crossings of a modal coordinate (half a period apart).
fn angular_frequency(crossings: &[f64]) -> f64 {
    PI * (crossings.len() - 1) as f64 / (crossings[crossings.len() - 1] - crossings[0])
}

/// Step `sim` for `steps` and return the times at which `q` changes sign.
fn zero_crossings(sim: &mut Simulation, steps: usize, q: impl Fn(&Simulation) -> f64) -> Result<Vec<f64>> {
    let (mut crossings, mut prev) = (Vec::new(), (sim.time, q(sim)));
    for _ in 0..steps {
        sim.step()?;
        let now = (sim.time, q(sim));
        if prev.1 * now.1 < 0.0 {
            crossings.push(prev.0 + (now.0 - prev.0) * prev.1 / (prev.1 - now.1));
        }
        prev = now;
    }
    Ok(crossings)
}

/// Speed (m/s), theory and elements per wavelength of a free–free standing wave of `modes` half
/// wavelengths over a strip, polarisation `c` (0: P, displacement along x; 1: S, along z).
/// `plane`: the other displacement component of every element held (plane-wave kinematics, no
/// boundary layer); else only the top and bottom elements (rollers).
fn standing_wave(packing: Packing, nu: f64, c: usize, modes: f64, plane: bool) -> Result<(f64, f64, f64)> {
    standing_wave_sized(packing, nu, c, modes, plane, 0.01, 12.0)
}

/// The elastic-wave law with the default variants and α.
fn wave_law(model: &Model) -> Box<dyn Interaction> {
    Box::new(ElasticWave::new(model, ElasticWaveParams { hourglass: DEFAULT_HOURGLASS, ..Default::default() }))
}

/// The same on a 1.6 m strip of elements of radius r, `rows` r high.
fn standing_wave_sized(packing: Packing, nu: f64, c: usize, modes: f64, plane: bool, r: f64, rows: f64) -> Result<(f64, f64, f64)> {
    standing_wave_with(&wave_law, packing, nu, c, modes, plane, r, rows)
}

/// The same with the interaction law made by `law`.
#[allow(clippy::too_many_arguments)]
fn standing_wave_with(law: &dyn Fn(&Model) -> Box<dyn Interaction>, packing: Packing, nu: f64, c: usize, modes: f64, plane: bool, r: f64, rows: f64) -> Result<(f64, f64, f64)> {
    let (w, h) = (1.6, rows * r);
    let model = block(material(nu), packing, w, h, r, 21)?;
    let e = &model.elements;
    let bottom = (0..e.len()).map(|i| e.reference[i][1] - e.radius[i]).fold(f64::INFINITY, f64::min);
    let top = (0..e.len()).map(|i| e.reference[i][1] + e.radius[i]).fold(f64::NEG_INFINITY, f64::max);
    let rollers: Vec<u32> = (0..e.len() as u32)
        .filter(|&i| {
            let (z, ri) = (e.reference[i as usize][1], e.radius[i as usize]);
            plane || z - ri < bottom + 0.5 * r || z + ri > top - 0.5 * r
        })
        .collect();
    let mode = |x: f64| (modes * PI * x / w).cos();
    let bc = hold("rollers", rollers, if c == 0 { dof::Z } else { dof::X });
    let laws = vec![law(&model)];
    let mut sim = Simulation::new(model, laws, vec![bc], [0.0, 0.0], 1.0)?;
    sim.dt = 0.5 * sim.critical_step().dt_critical;
    for i in 0..sim.model.elements.len() {
        let x = sim.model.elements.reference[i][0];
        sim.model.elements.position[i][c] += 1e-6 * mode(x);
    }
    let q = |sim: &Simulation| {
        let e = &sim.model.elements;
        (0..e.len()).map(|i| e.mass[i] * e.displacement(i)[c] * mode(e.reference[i][0])).sum::<f64>()
    };
    let mat = material(nu);
    let modulus = if c == 0 { mat.p_wave_modulus(sim.model.plane) } else { mat.shear_modulus() };
    let c0 = (modulus / mat.density).sqrt();
    let period = 2.0 * w / modes / c0;
    let steps = (3.0 * period / sim.dt) as usize;
    let crossings = zero_crossings(&mut sim, steps, q)?;
    if crossings.len() < 2 {
        return Err(crate::error::Error::input("wave.speeds", format!("{packing:?} ν = {nu}"), "the standing wave did not oscillate"));
    }
    let omega = angular_frequency(&crossings);
    let speed = omega * w / (modes * PI);
    let epw = 2.0 * w / modes / (2.0 * r);
    Ok((speed, c0, epw))
}

fn speeds() -> Result<CaseResult> {
    let (mut label, mut measured, mut error) = (vec![], vec![], vec![]);
    let mut worst: (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut rows = Vec::new();
    // The random strip is 48 radii high: its rough free surfaces soften a thinner one (ν = 0.45,
    // P: 1.6 % slow at 12 radii, 1.3 % at 24, 0.5 % at 48).
    for (p, (packing, height)) in [(Packing::Hexagonal, 12.0), (Packing::Random, 48.0)].into_iter().enumerate() {
        for (k, nu) in [0.0, 0.25, 0.33, 0.45].into_iter().enumerate() {
            for c in 0..2 {
                let (v, c0, _) = standing_wave_sized(packing, nu, c, 1.0, true, 0.01, height)?;
                let err = relative(v, c0);
                if err >= worst.2 {
                    worst = (c0, v, err);
                }
                rows.push(format!("{packing:?} ν={nu} {}: {:.4}", if c == 0 { "P" } else { "S" }, v / c0));
                label.push((p * 8 + k * 2 + c) as f64);
                measured.push(v / c0);
                error.push(err);
            }
        }
    }
    // Dispersion on the hexagonal block: P speed against elements per wavelength.
    let (mut epw, mut ratio) = (vec![], vec![]);
    for modes in [1.0, 4.0, 8.0, 12.0, 16.0, 24.0] {
        let (v, c0, n) = standing_wave(Packing::Hexagonal, 0.25, 0, modes, true)?;
        epw.push(n);
        ratio.push(v / c0);
    }
    // The pore-spring law on a hexagonal strip 48 radii high (its surface rows, with half their
    // links, soften a 12-radii strip by 8 % in P and 15 % in S at ν = 1/4): calibrated to E and ν
    // where ν is reachable (ν ≤ 1/4 in plane strain), else to the material's μ at ν = 1/4.
    let (mut pore_label, mut pore_ratio) = (vec![], vec![]);
    let mut pore_rows = Vec::new();
    for (k, nu) in [0.0, 0.25, 0.33, 0.45].into_iter().enumerate() {
        let mat = material(nu);
        let reach = crate::laws::pore_springs::reachable_poisson(Plane::Strain).1;
        let target = if nu <= reach {
            ElasticConstants { youngs_modulus: mat.youngs_modulus, poisson_ratio: nu }
        } else {
            ElasticConstants { youngs_modulus: 2.0 * mat.shear_modulus() * (1.0 + reach), poisson_ratio: reach }
        };
        let (c1, c2) = calibrate(&mat, target, Plane::Strain).map_err(|m| crate::error::Error::input("wave.speeds", nu, m))?;
        let pore = move |m: &Model| -> Box<dyn Interaction> { Box::new(super::pore::pore(m, c1, c2, Breakage::None)) };
        for c in 0..2 {
            let (v, c0, _) = standing_wave_with(&pore, Packing::Hexagonal, nu, c, 1.0, true, 0.01, 48.0)?;
            pore_label.push((k * 2 + c) as f64);
            pore_ratio.push(v / c0);
            pore_rows.push(format!("ν={nu} {}: {:.4}", if c == 0 { "P" } else { "S" }, v / c0));
        }
    }
    // The same strip with only the top and bottom elements on rollers: the boundary layer.
    let rollers: Vec<f64> = (0..2).map(|c| standing_wave(Packing::Hexagonal, 0.25, c, 1.0, false).map(|(v, c0, _)| v / c0)).collect::<Result<_>>()?;
    Ok(result(
        "wave.speeds",
        &format!("largest relative error of P and S speeds (free–free standing wave over a 1.6 m strip 12 radii (hexagonal) or 48 radii (random) high, 160 elements per wavelength, plane-wave kinematics: the other displacement component held, conservative form, cell gradient, α = 0.1; speed / theory: {}; pore-spring law on a hexagonal strip 48 radii high, for comparison (calibrated to E and ν where ν ≤ 1/4, else to μ at ν = 1/4): {})", rows.join(", "), pore_rows.join(", ")),
        "plane-strain theory √((λ+2μ)/ρ), √(μ/ρ)",
        worst.0,
        worst.1,
        worst.2,
        0.01,
        vec![("variant".into(), label), ("speed_ratio".into(), measured), ("error".into(), error), ("epw".into(), epw), ("epw_ratio".into(), ratio), ("rollers_hex_nu025".into(), rollers), ("pore_variant".into(), pore_label), ("pore_speed_ratio".into(), pore_ratio)],
    ))
}

/// Lanczos steps allowed to `modal_frequency`.
const LANCZOS_STEPS: usize = 4000;

/// The angular frequency of the law's small-strain operator K with the lumped masses M that the
/// displacement field `shape` excites most, and the Rayleigh quotient's frequency of `shape`
/// itself. Lanczos on A = M^-½ K M^-½ from q₁ ∝ M^½ shape (no
/// reorthogonalisation: lost orthogonality only repeats converged Ritz values): the Ritz value
/// θ whose vector has the largest component along q₁, accepted when its residual β |s_m| is
/// below 1e-7 θ: an eigenvalue of A lies that close to θ, so ω is within 5e-8 relative.
fn modal_frequency(model: &Model, law: &dyn Interaction, shape: &[Vec2]) -> Result<(f64, f64)> {
    let n = model.elements.len();
    let root: Vec<f64> = model.elements.mass.iter().map(|m| m.sqrt()).collect();
    let dot = |a: &[Vec2], b: &[Vec2]| a.iter().zip(b).map(|(p, q)| p[0] * q[0] + p[1] * q[1]).sum::<f64>();
    let mut q: Vec<Vec2> = (0..n).map(|i| scale(shape[i], root[i])).collect();
    let start = dot(&q, &q).sqrt();
    q.iter_mut().for_each(|v| *v = scale(*v, 1.0 / start));
    let mut prev = vec![[0.0; 2]; n];
    let (mut v, mut y) = (Dofs::zeros(n), Dofs::zeros(n));
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    for step in 1..=LANCZOS_STEPS {
        for i in 0..n {
            v.translation[i] = scale(q[i], 1.0 / root[i]);
        }
        y.fill_zero();
        law.add_stiffness_product(model, &v, &mut y);
        let back = beta.last().copied().unwrap_or(0.0);
        let mut z: Vec<Vec2> = (0..n).map(|i| sub(scale(y.translation[i], 1.0 / root[i]), scale(prev[i], back))).collect();
        let a = dot(&z, &q);
        z.iter_mut().zip(&q).for_each(|(zi, qi)| *zi = sub(*zi, scale(*qi, a)));
        let b = dot(&z, &z).sqrt();
        alpha.push(a);
        if step % 20 == 0 {
            let ritz = crate::simulation::tridiagonal_eigen(&alpha, &beta).ok_or_else(|| crate::error::Error::input("modal_frequency", step, "the Lanczos matrix's eigenvalues did not converge"))?;
            let (theta, _, last) = ritz.into_iter().fold((0.0f64, 0.0f64, 0.0f64), |best, r| if r.1.abs() > best.1.abs() { r } else { best });
            if b * last.abs() <= 1e-7 * theta {
                return Ok((theta.sqrt(), alpha[0].max(0.0).sqrt()));
            }
        }
        beta.push(b);
        prev = std::mem::replace(&mut q, z.iter().map(|zi| scale(*zi, 1.0 / b)).collect());
    }
    Err(crate::error::Error::input("modal_frequency", LANCZOS_STEPS, "the Lanczos iteration did not converge in this many steps"))
}

/// A free 1 m square plate of n × n cells of `packing` and its Lamé mode u_x = cos kx sin kz,
/// u_z = −sin kx cos kz, k = π/L: divergence-free with σ_xz ≡ 0 and σ_xx, σ_zz vanishing on their
/// edges, so an exact traction-free mode with ω = √2 k c_s for any ν. The plate is the union of
/// the cells, so L = √ΣA (the cells' outer edges, not the outer elements' centres). Returns the
/// model, the mode shape at the element centres and L.
fn lame_plate(packing: Packing, nu: f64, n: usize) -> Result<(Model, Vec<Vec2>, f64)> {
    let model = block(material(nu), packing, 1.0, 1.0, 0.5 / n as f64, 0)?;
    let e = &model.elements;
    let l = e.area.iter().sum::<f64>().sqrt();
    let k = PI / l;
    let shape = e.reference.iter().map(|&[x, z]| [(k * x).cos() * (k * z).sin(), -(k * x).sin() * (k * z).cos()]).collect();
    Ok((model, shape, l))
}

/// On the plate of `lame_plate`: the element size 2r, the signed relative error of the law's
/// frequency of the Lamé mode against √2 π c_s / L, and that of the mode shape's own Rayleigh
/// quotient.
fn lame_mode(packing: Packing, nu: f64, n: usize) -> Result<(f64, f64, f64)> {
    let (model, shape, l) = lame_plate(packing, nu, n)?;
    let law = wave_law(&model);
    let (omega, quotient) = modal_frequency(&model, law.as_ref(), &shape)?;
    let mat = material(nu);
    let reference = 2f64.sqrt() * PI / l * (mat.shear_modulus() / mat.density).sqrt();
    Ok((2.0 * model.elements.radius[0], omega / reference - 1.0, quotient / reference - 1.0))
}

/// Slope of log error against log size between the two finest sizes.
fn observed_order(size: &[f64], error: &[f64]) -> f64 {
    let k = size.len();
    (error[k - 1] / error[k - 2]).abs().ln() / (size[k - 1] / size[k - 2]).ln()
}

/// Frequency error of the Lamé mode of a free square plate against element size, on square and
/// hexagonal lattices; the observed order is the slope of log error against log size between the
/// two finest sizes. The free–free P strip of wave.speeds (λ = 0.8 m) is reported beside it.
fn convergence() -> Result<CaseResult> {
    let nu = 0.25;
    let mut series = Vec::new();
    let mut orders = Vec::new();
    let mut rows = Vec::new();
    for (name, packing) in [("square", Packing::Square), ("hexagonal", Packing::Hexagonal)] {
        let (mut size, mut error, mut quotient) = (vec![], vec![], vec![]);
        for n in [8, 16, 32, 64, 128] {
            let (d, e, q) = lame_mode(packing, nu, n)?;
            size.push(d);
            error.push(e);
            quotient.push(q);
        }
        let order = observed_order(&size, &error);
        rows.push(format!("{name} lattice: errors {:?}, order {order:.3}", error.iter().map(|e| format!("{e:+.2e}")).collect::<Vec<_>>()));
        orders.push(order);
        series.push((format!("{name}_size"), size));
        series.push((format!("{name}_error"), error));
        series.push((format!("{name}_quotient"), quotient));
    }
    let (mut size, mut error) = (vec![], vec![]);
    for r in [0.04, 0.02, 0.01, 0.005] {
        let (v, c0, _) = standing_wave_sized(Packing::Hexagonal, nu, 0, 4.0, true, r, 12.0)?;
        size.push(2.0 * r);
        error.push(v / c0 - 1.0);
    }
    let strip = observed_order(&size, &error);
    series.push(("strip_size".into(), size));
    series.push(("strip_error".into(), error));
    series.push(("orders".into(), vec![orders[0], orders[1], strip]));
    Ok(result(
        "wave.convergence",
        &format!(
            "observed order of the frequency error of the Lamé mode (u_x = cos kx sin kz, u_z = −sin kx cos kz, k = π/L) of a free 1 m square plate, ν = {nu}, between the two finest element sizes d = L/64 and L/128, frequency from Lanczos on the law's stiffness with lumped masses; {}; error: the larger |order − 2| of the two lattices; free–free P strip (λ = 0.8 m, hexagonal) for comparison: order {strip:.3}",
            rows.join("; ")
        ),
        "Lamé mode, exact for free edges and any ν: ω = √2 π c_s / L; second-order differences: error ∝ d²",
        2.0,
        orders[0],
        orders.iter().map(|o| (o - 2.0).abs()).fold(0.0, f64::max),
        0.2,
        series,
    ))
}

/// Root ξ = c_R/c_s of the Rayleigh equation (2 − ξ²)² = 4 √(1 − κ²ξ²) √(1 − ξ²), κ = c_s/c_p.
pub(crate) fn rayleigh_ratio(kappa: f64) -> f64 {
    let f = |x: f64| (2.0 - x * x).powi(2) - 4.0 * (1.0 - kappa * kappa * x * x).sqrt() * (1.0 - x * x).sqrt();
    let (mut lo, mut hi) = (0.5, 0.999_999);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(lo) * f(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A standing Rayleigh wave under the free top of a deep hexagonal block: two wavelengths
/// between rollers (x held) at the ends, bottom fixed, released from the exact eigenmode shape.
fn rayleigh() -> Result<CaseResult> {
    let nu = 0.25;
    let (r, wavelength, depth) = (0.01, 0.8, 1.2);
    let mat = material(nu);
    let model = block(mat.clone(), Packing::Hexagonal, 2.0 * wavelength + 2.0 * r, depth, r, 0)?;
    let e = &model.elements;
    let n = e.len();
    let x_a = e.reference.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let top = e.reference.iter().map(|p| p[1]).fold(0.0, f64::max);
    let ends: Vec<u32> = (0..n as u32).filter(|&i| (e.reference[i as usize][0] - x_a).abs() < 0.5 * r || (e.reference[i as usize][0] - x_a - 2.0 * wavelength).abs() < 0.5 * r).collect();
    let bottom: Vec<u32> = (0..n as u32).filter(|&i| e.reference[i as usize][1] < 2.0 * r).collect();
    let bcs = vec![hold("ends", ends.iter().filter(|i| !bottom.contains(i)).copied().collect(), dof::X), hold("bottom", bottom, dof::X | dof::Z)];
    let mut sim = simulation(model, ElasticWaveParams::default(), bcs, 0.5)?;
    let plane = sim.model.plane;
    let (cs, cp) = (mat.shear_modulus().sqrt() / mat.density.sqrt(), mat.p_wave_speed(plane));
    let xi = rayleigh_ratio(cs / cp);
    let (q, s) = ((1.0 - xi * xi * cs * cs / (cp * cp)).sqrt(), (1.0 - xi * xi).sqrt());
    let k = 2.0 * PI / wavelength;
    // Depth profiles of the eigenmode (y = depth below the surface).
    let fx = |y: f64| (-k * q * y).exp() - 2.0 * q * s / (1.0 + s * s) * (-k * s * y).exp();
    let fz = |y: f64| q * ((-k * q * y).exp() - 2.0 / (1.0 + s * s) * (-k * s * y).exp());
    let e = &mut sim.model.elements;
    for i in 0..n {
        let [x, z] = e.reference[i];
        let (xl, y) = (x - x_a, top - z);
        e.position[i][0] += 1e-6 * (-fx(y) * (k * xl).sin());
        e.position[i][1] += 1e-6 * (fz(y) * (k * xl).cos());
    }
    let surface: Vec<usize> = (0..n).filter(|&i| e.reference[i][1] > top - 0.5 * r).collect();
    let modal = |sim: &Simulation| surface.iter().map(|&i| sim.model.elements.displacement(i)[1] * (k * (sim.model.elements.reference[i][0] - x_a)).cos()).sum::<f64>();
    let period = wavelength / (xi * cs);
    let steps = (3.0 * period / sim.dt) as usize;
    let crossings = zero_crossings(&mut sim, steps, modal)?;
    if crossings.len() < 2 {
        return Err(crate::error::Error::input("wave.rayleigh", "surface mode", "did not oscillate"));
    }
    let speed = angular_frequency(&crossings) / k;
    let reference = xi * cs;
    Ok(result(
        "wave.rayleigh",
        &format!(
            "Rayleigh-wave speed from a standing surface wave (λ = 0.8 m = 40 element diameters, block 1.2 m deep, ν = 0.25 plane strain, conservative form, α = 0.1); c_R/c_s measured {:.4}, Rayleigh root {xi:.4}",
            speed / cs
        ),
        "root of the Rayleigh equation (2 − ξ²)² = 4√(1 − κ²ξ²)√(1 − ξ²)",
        reference,
        speed,
        relative(speed, reference),
        0.02,
        vec![("crossings".into(), crossings)],
    ))
}

/// A P pulse crossing the interface of a two-layer hexagonal strip (the right layer four times
/// stiffer, same density: Z₂ = 2 Z₁), plane-wave kinematics. Returns (reflected, transmitted)
/// peak displacements over the incident one.
fn interface() -> Result<CaseResult> {
    let (w, h, r) = (4.0, 0.12, 0.01);
    let soft = material(0.25);
    let mut stiff = material(0.25);
    stiff.name = "stiff".into();
    stiff.youngs_modulus *= 4.0;
    let mut model = block(soft.clone(), Packing::Hexagonal, w, h, r, 0)?;
    model.materials.push(stiff.clone());
    let e = &mut model.elements;
    for i in 0..e.len() {
        if e.reference[i][0] > 0.5 * w {
            e.material[i] = 1;
            e.mass[i] = stiff.density * e.area[i] * model.depth;
            e.inertia[i] = 0.5 * e.mass[i] * e.radius[i] * e.radius[i];
        }
    }
    let all: Vec<u32> = (0..e.len() as u32).collect();
    let mut sim = simulation(model, ElasticWaveParams::default(), vec![hold("plane", all, dof::Z)], 0.5)?;
    let plane = sim.model.plane;
    let (c1, c2) = (soft.p_wave_speed(plane), stiff.p_wave_speed(plane));
    let (z1, z2) = (soft.density * c1, stiff.density * c2);
    // Right-going Gaussian pulse u = A g(x − x₀), v = −c₁ A g′(x − x₀).
    let (amplitude, x0, width) = (1e-6, 0.25 * w, 0.1);
    let e = &mut sim.model.elements;
    for i in 0..e.len() {
        let s = (e.reference[i][0] - x0) / width;
        let g = (-0.5 * s * s).exp();
        e.position[i][0] += amplitude * g;
        e.velocity[i][0] = c1 * amplitude * g * s / width;
    }
    // Stop when the transmitted pulse has run 0.3 w past the interface.
    let t_end = (0.5 * w - x0) / c1 + 0.3 * w / c2;
    let steps = (t_end / sim.dt) as usize;
    sim.run(steps as u64)?;
    let e = &sim.model.elements;
    let (mut reflected, mut transmitted) = (0.0f64, 0.0f64);
    let (mut x, mut u) = (vec![], vec![]);
    for i in 0..e.len() {
        let (xi, ui) = (e.reference[i][0], e.displacement(i)[0]);
        if xi < 0.5 * w - 3.0 * width {
            reflected = if ui.abs() > reflected.abs() { ui } else { reflected };
        } else if xi > 0.5 * w + 3.0 * width {
            transmitted = if ui.abs() > transmitted.abs() { ui } else { transmitted };
        }
        if e.reference[i][1] < 2.0 * r {
            x.push(xi);
            u.push(ui / amplitude);
        }
    }
    let (rr, tt) = (reflected / amplitude, transmitted / amplitude);
    let (r_ref, t_ref) = ((z1 - z2) / (z1 + z2), 2.0 * z1 / (z1 + z2));
    let err = ((rr - r_ref).abs() / r_ref.abs()).max((tt - t_ref).abs() / t_ref);
    Ok(result(
        "wave.interface",
        &format!(
            "largest relative error of the reflected and transmitted displacement amplitudes of a P pulse (Gaussian, σ = 10 cm = 5 element diameters) crossing a layer interface with Z₂/Z₁ = {:.2}: reflected {rr:.4} (theory {r_ref:.4}), transmitted {tt:.4} (theory {t_ref:.4}); plane-wave kinematics, conservative form with per-element moduli",
            z2 / z1
        ),
        "impedance formulas R = (Z₁ − Z₂)/(Z₁ + Z₂), T = 2Z₁/(Z₁ + Z₂) for displacement",
        t_ref,
        tt,
        err,
        0.03,
        vec![("x".into(), x), ("u".into(), u), ("coefficients".into(), vec![rr, tt, r_ref, t_ref])],
    ))
}

#[cfg(test)]
mod tests {
    fn check(id: &str) {
        let case = super::super::registry().into_iter().find(|c| c.id == id).unwrap();
        let r = (case.run)().unwrap();
        println!("{id}: {} measured {:.4e} error {:.3e} series {:?}", r.measures, r.measured, r.error, r.series.iter().find(|s| s.0 == "epw_ratio" || s.0 == "omega_ratio"));
        assert!(r.passed, "{id}: {} — measured {} vs reference {} (error {:.3e} > tolerance {:.1e})", r.measures, r.measured, r.reference, r.error, r.tolerance);
    }

    #[test]
    fn lanczos_frequency_matches_the_time_signal_of_the_released_mode() {
        // Released from the Lamé shape, the 16 × 16 plate oscillates (overlap 0.9999) in the mode
        // whose frequency the Lanczos iteration gives; leapfrog's own shift is undone by
        // ω = (2/Δt) sin(ω_Δt Δt/2).
        use super::*;
        use crate::geom::{add, dot};
        for packing in [Packing::Square, Packing::Hexagonal] {
            let l = lame_plate(packing, 0.25, 16).unwrap().2;
            assert!((l - 1.0).abs() < 1e-12, "{packing:?}: the cells cover {l}² m², not the 1 m plate");
        }
        let (model, shape, _) = lame_plate(Packing::Square, 0.25, 16).unwrap();
        let law = wave_law(&model);
        let (lanczos, _) = modal_frequency(&model, law.as_ref(), &shape).unwrap();
        let mut sim = Simulation::new(model, vec![law], vec![], [0.0, 0.0], 1.0).unwrap();
        sim.dt = 0.5 * sim.critical_step().dt_critical;
        for (p, s) in sim.model.elements.position.iter_mut().zip(&shape) {
            *p = add(*p, scale(*s, 1e-7));
        }
        let modal = |sim: &Simulation| {
            let e = &sim.model.elements;
            (0..e.len()).map(|i| e.mass[i] * dot(e.displacement(i), shape[i])).sum::<f64>()
        };
        let steps = (20.0 * 2.0 * PI / lanczos / sim.dt) as usize;
        let crossings = zero_crossings(&mut sim, steps, modal).unwrap();
        let stepped = angular_frequency(&crossings);
        let signal = 2.0 / sim.dt * (0.5 * stepped * sim.dt).sin();
        assert!(relative(signal, lanczos) < 1e-6, "time signal {signal}, Lanczos {lanczos}");
    }
    #[test]
    fn wave_convergence() {
        check("wave.convergence");
    }
    #[test]
    fn wave_interface() {
        check("wave.interface");
    }
    #[test]
    fn wave_rayleigh() {
        check("wave.rayleigh");
    }
    #[test]
    fn rayleigh_root_matches_the_known_value_for_poisson_solid() {
        // ν = 1/4 (plane strain): c_R/c_s = √(2 − 2/√3) = 0.91940 (Rayleigh 1885).
        let kappa = 1.0 / 3f64.sqrt();
        assert!((super::rayleigh_ratio(kappa) - (2.0 - 2.0 / 3f64.sqrt()).sqrt()).abs() < 1e-9);
    }
    #[test]
    fn wave_hourglass() {
        check("wave.hourglass");
    }
    #[test]
    fn wave_speeds() {
        check("wave.speeds");
    }
}
