//! Verification of plain DEM contact (element springs) and the integrator.

use std::f64::consts::PI;

use super::{relative, result, Case, CaseResult};
use crate::boundary::{BoundaryCondition, Prescription};
use crate::error::Result;
use crate::geom::Wall;
use crate::laws::element_springs::{ElementSpringParams, ElementSprings};
use crate::laws::Interaction;
use crate::material::Material;
use crate::model::{dof, Model};
use crate::simulation::{Damping, Simulation};

pub fn cases() -> Vec<Case> {
    vec![
        Case { id: "dem.collision_energy", run: collision_energy },
        Case { id: "dem.restitution", run: restitution },
        Case { id: "dem.incline", run: incline },
        Case { id: "dem.energy_drift", run: energy_drift },
        Case { id: "dem.critical_dt", run: critical_dt },
    ]
}

fn material(friction_angle: f64, damping_ratio: f64) -> Material {
    Material {
        name: "test".into(),
        youngs_modulus: 1e7,
        poisson_ratio: 0.25,
        density: 2000.0,
        friction_angle,
        cohesion: 0.0,
        tensile_strength: 0.0,
        damping_ratio,
        crushing: None,
    }
}

/// Discs with the disc area π r² as their tributary area.
fn disc_model(m: Material, discs: &[(f64, f64, f64)]) -> Model {
    let rho = m.density;
    let mut model = Model::new(vec![m]);
    for &(x, z, r) in discs {
        model.elements.push([x, z], r, PI * r * r, 0, 0, rho, 1.0);
    }
    model
}

fn springs(model: &Model, kn: f64, shear_ratio: f64, skin: f64) -> Vec<Box<dyn Interaction>> {
    vec![Box::new(ElementSprings::new(model, ElementSpringParams { normal_stiffness: Some(kn), shear_ratio, skin }))]
}

const KN: f64 = 1e6;

/// Two equal discs approach head-on, collide and separate; returns the simulation after separation.
fn head_on(zeta: f64, steps_per_contact: f64) -> Result<(Simulation, f64, Vec<f64>, Vec<f64>)> {
    let r = 0.05;
    let model = disc_model(material(0.0, zeta), &[(0.0, 0.0, r), (2.0 * r + 0.002, 0.0, r)]);
    let m = model.elements.mass[0];
    let t_contact = PI / (KN / (0.5 * m)).sqrt();
    let laws = springs(&model, KN, 0.0, 0.01);
    let mut sim = Simulation::new(model, laws, vec![], [0.0, 0.0], t_contact / steps_per_contact)?;
    let v0 = 1.0;
    sim.model.elements.velocity[0] = [0.5 * v0, 0.0];
    sim.model.elements.velocity[1] = [-0.5 * v0, 0.0];
    let (mut time, mut kinetic) = (vec![], vec![]);
    let steps = ((0.004 / v0 + 2.0 * t_contact) / sim.dt) as u64;
    for _ in 0..steps {
        sim.step()?;
        time.push(sim.time);
        kinetic.push(sim.energy().kinetic);
    }
    Ok((sim, v0, time, kinetic))
}

fn collision_energy() -> Result<CaseResult> {
    let (sim, v0, time, kinetic) = head_on(0.0, 200.0)?;
    let m = sim.model.elements.mass[0];
    let initial = 2.0 * 0.5 * m * (0.5 * v0) * (0.5 * v0);
    let last = *kinetic.last().unwrap();
    Ok(result(
        "dem.collision_energy",
        "relative change of kinetic energy over an undamped head-on collision of two equal discs (dt = contact time / 200)",
        "energy conservation (elastic contact, no damping)",
        initial,
        last,
        relative(last, initial),
        1e-6,
        vec![("time".into(), time), ("kinetic".into(), kinetic)],
    ))
}

/// Restitution of the linear spring–dashpot whose force is cut at zero (no attraction):
/// contact ends when k δ + c δ̇ = 0 (Schwager & Pöschel, Phys. Rev. E 75, 051304, 2007).
pub fn restitution_closed_form(zeta: f64) -> f64 {
    let (w0, beta) = (1.0, zeta);
    let wd = (w0 * w0 - beta * beta).sqrt();
    let phase = if w0 * w0 > 2.0 * beta * beta {
        PI - (2.0 * beta * wd / (w0 * w0 - 2.0 * beta * beta)).atan()
    } else {
        (2.0 * beta * wd / (2.0 * beta * beta - w0 * w0)).atan()
    };
    let te = phase / wd;
    (-beta * te).exp() * ((beta / wd) * (wd * te).sin() - (wd * te).cos())
}

fn restitution() -> Result<CaseResult> {
    let zetas = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let (mut measured_all, mut reference_all, mut classic) = (vec![], vec![], vec![]);
    let mut worst = (0.0, 0.0, 0.0);
    for &zeta in &zetas {
        let (sim, v0, _, _) = head_on(zeta, 1000.0)?;
        let e = (sim.model.elements.velocity[1][0] - sim.model.elements.velocity[0][0]) / v0;
        let reference = restitution_closed_form(zeta);
        if relative(e, reference) >= worst.2 {
            worst = (reference, e, relative(e, reference));
        }
        measured_all.push(e);
        reference_all.push(reference);
        classic.push((-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp());
    }
    Ok(result(
        "dem.restitution",
        "coefficient of restitution of a head-on collision against the damping ratio (worst of 0.05 ≤ ζ ≤ 0.6)",
        "closed form of the linear dashpot with force cut at zero (Schwager & Pöschel 2007)",
        worst.0,
        worst.1,
        worst.2,
        0.01,
        vec![("zeta".into(), zetas.to_vec()), ("measured".into(), measured_all), ("closed_form".into(), reference_all), ("exp_formula".into(), classic)],
    ))
}

/// Whether a non-rotating disc resting on a floor slides when gravity is tilted by `angle` degrees.
fn slides(angle: f64, friction_angle: f64) -> Result<bool> {
    let r = 0.05;
    let g = 9.81;
    let mut model = disc_model(material(friction_angle, 0.5), &[(0.0, r, r)]);
    model.walls.push(Wall { name: "floor".into(), a: [-10.0, 0.0], b: [10.0, 0.0], material: 0, velocity: [0.0; 2], active: true });
    let m = model.elements.mass[0];
    let (s, c) = angle.to_radians().sin_cos();
    // Start at the static overlap so that the normal spring does not ring.
    model.elements.position[0][1] = r - m * g * c / KN;
    let laws = springs(&model, KN, 0.5, 0.01);
    let hold = BoundaryCondition { group: "disc".into(), elements: vec![0], dofs: dof::ROT, prescription: Prescription::Fixed };
    let dt = 0.05 * (m / KN).sqrt();
    let mut sim = Simulation::new(model, laws, vec![hold], [g * s, -g * c], dt)?;
    sim.damping = Damping { local: 0.7, ..Default::default() };
    let steps = (0.5 / dt) as u64;
    sim.run(steps)?;
    let settled = sim.model.elements.position[0][0];
    sim.run(steps)?;
    // Stuck, the tangential spring holds the disc within its elastic shift m g sin β / k_s and the
    // damped ringing dies out; sliding, it keeps moving down the slope.
    let elastic_shift = m * g * s / (0.5 * KN);
    Ok(sim.model.elements.position[0][0] - settled > 1e-3 * elastic_shift.max(1e-12))
}

fn incline() -> Result<CaseResult> {
    let phi = 25.0;
    let (mut lo, mut hi) = (phi - 5.0, phi + 5.0);
    if slides(lo, phi)? || !slides(hi, phi)? {
        return Ok(result("dem.incline", "sliding angle", "Coulomb", phi, f64::NAN, f64::INFINITY, 0.5, vec![]));
    }
    let (mut tried, mut outcome) = (vec![], vec![]);
    while hi - lo > 0.01 {
        let mid = 0.5 * (lo + hi);
        let s = slides(mid, phi)?;
        tried.push(mid);
        outcome.push(if s { 1.0 } else { 0.0 });
        if s {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let measured = 0.5 * (lo + hi);
    Ok(result(
        "dem.incline",
        "incline angle (degrees) at which a non-rotating disc starts to slide, μ = tan 25° (absolute error in degrees)",
        "Coulomb friction: sliding when tan β > μ, β = arctan μ",
        phi,
        measured,
        (measured - phi).abs(),
        0.5,
        vec![("angle".into(), tried), ("slid".into(), outcome)],
    ))
}

const DRIFT_SAFETY: f64 = 0.025;

fn energy_drift() -> Result<CaseResult> {
    let (w, h, r) = (1.0, 1.0, 0.04);
    let mut discs = vec![];
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for row in 0..8 {
        for col in 0..10 {
            let rr = r * (0.7 + 0.3 * rnd());
            discs.push((0.05 + 0.1 * col as f64, 0.05 + 0.1 * row as f64, rr));
        }
    }
    let mut model = disc_model(material(0.0, 0.0), &discs);
    for (name, a, b) in [("floor", [0.0, 0.0], [w, 0.0]), ("left", [0.0, 0.0], [0.0, h]), ("right", [w, 0.0], [w, h]), ("top", [0.0, h], [w, h])] {
        model.walls.push(Wall { name: name.into(), a, b, material: 0, velocity: [0.0; 2], active: true });
    }
    for (i, v) in model.elements.velocity.iter_mut().enumerate() {
        let a = 2.0 * PI * (i as f64 * 0.618).fract();
        *v = [2.0 * a.cos(), 2.0 * a.sin()];
    }
    let laws = springs(&model, KN, 0.0, 0.01);
    let mut sim = Simulation::new(model, laws, vec![], [0.0, -9.81], 1.0)?;
    let crit = sim.critical_step();
    sim.dt = DRIFT_SAFETY * crit.dt_critical;
    let e0 = sim.energy().mechanical();
    let (mut time, mut drift) = (vec![], vec![]);
    let mut worst: f64 = 0.0;
    for k in 0..100_000u64 {
        sim.step()?;
        let d = (sim.energy().mechanical() - e0) / e0;
        worst = worst.max(d.abs());
        if k % 500 == 0 {
            time.push(sim.time);
            drift.push(d);
        }
    }
    Ok(result(
        "dem.energy_drift",
        "largest relative change of total energy (kinetic + gravity + elastic) over 1e5 undamped, frictionless steps of 80 discs bouncing in a box (dt = 0.025 × critical)",
        "energy conservation",
        e0,
        e0 * (1.0 + worst),
        worst,
        1e-3,
        vec![("time".into(), time), ("drift".into(), drift)],
    ))
}

/// Largest natural frequency of n free masses on springs k between two fixed ends.
pub fn chain_omega_max(n: usize, k: f64, m: f64) -> f64 {
    2.0 * (k / m).sqrt() * (n as f64 * PI / (2.0 * (n as f64 + 1.0))).sin()
}

fn critical_dt() -> Result<CaseResult> {
    let (n, r) = (20usize, 0.05);
    let discs: Vec<_> = (0..n + 2).map(|i| (2.0 * r * i as f64, 0.0, r)).collect();
    let model = disc_model(material(30.0, 0.0), &discs);
    let m = model.elements.mass[0];
    let laws = springs(&model, KN, 0.25, 0.001);
    let ends = BoundaryCondition { group: "ends".into(), elements: vec![0, (n + 1) as u32], dofs: dof::X | dof::Z | dof::ROT, prescription: Prescription::Fixed };
    let mut sim = Simulation::new(model, laws, vec![ends], [0.0, 0.0], 1e-6)?;
    let crit = sim.critical_step();
    let reference = chain_omega_max(n, KN, m);
    Ok(result(
        "dem.critical_dt",
        "largest natural frequency (rad/s) of a chain of 20 touching discs between fixed ends, by Lanczos iteration on the assembled operator",
        "uniform spring chain: ω_max = 2√(k/m) sin(nπ / 2(n+1))",
        reference,
        crit.omega_power,
        relative(crit.omega_power, reference),
        0.01,
        vec![("iterations".into(), vec![crit.iterations as f64]), ("dt_cfl".into(), vec![crit.dt_cfl]), ("omega_pair".into(), vec![crit.omega_pair])],
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::super::check;

    #[test]
    fn restitution_closed_form_limits() {
        assert!((restitution_closed_form(0.0) - 1.0).abs() < 1e-12);
        // The cut force ends contact earlier, so restitution exceeds exp(−πζ/√(1−ζ²)).
        let z: f64 = 0.3;
        assert!(restitution_closed_form(z) > (-PI * z / (1.0 - z * z).sqrt()).exp());
    }


    #[test]
    fn dem_collision_energy() {
        check("dem.collision_energy");
    }
    #[test]
    fn dem_restitution() {
        check("dem.restitution");
    }
    #[test]
    fn dem_incline() {
        check("dem.incline");
    }
    #[test]
    fn dem_energy_drift() {
        check("dem.energy_drift");
    }
    #[test]
    fn dem_critical_dt() {
        check("dem.critical_dt");
    }
}
