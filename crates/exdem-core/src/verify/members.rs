//! Verification of structural members made of pore-spring elements: a cantilever against
//! Timoshenko beam theory.

use super::pore::{disc_model, material, pore};
use super::{relative, result, Case, CaseResult};
use crate::error::Result;
use crate::laws::pore_springs::{calibrate, ElasticConstants};
use crate::laws::Breakage;
use crate::laws::{Dofs, Interaction};
use crate::material::{Material, Plane};
use crate::members::{BuiltMember, Layout, Member};
use crate::model::{dof, Links, Model};
use crate::statics;

pub fn cases() -> Vec<Case> {
    vec![
        Case { id: "pore.cantilever_deflection", run: cantilever_deflection },
        Case { id: "pore.cantilever_frequency", run: cantilever_frequency },
    ]
}

const LENGTH: f64 = 10.0;
const DEPTH: f64 = 1.0;
/// Rows of the reported case, and the rows of the convergence series.
const ROWS: usize = 12;
const ROW_SERIES: [usize; 6] = [4, 6, 8, 10, 12, 16];

/// Cowper's shear coefficient of a rectangle.
fn shear_coefficient(nu: f64) -> f64 {
    10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)
}

/// Tip deflection of a Timoshenko cantilever under an end load P (per unit depth).
pub(crate) fn timoshenko_deflection(m: &Material, length: f64, depth: f64, load: f64) -> f64 {
    let (ei, ga) = (m.youngs_modulus * depth.powi(3) / 12.0, shear_coefficient(m.poisson_ratio) * m.shear_modulus() * depth);
    load * length.powi(3) / (3.0 * ei) + load * length / ga
}

/// Lowest angular frequency of a Timoshenko cantilever, by a fine finite-element model (linear
/// elements, one-point shear integration, lumped translational and rotary mass) and inverse
/// iteration on a dense Cholesky factor. Independent of the lattice; converged to < 1e-5 with
/// 200 elements (tested against the Euler–Bernoulli limit).
pub(crate) fn timoshenko_frequency(m: &Material, length: f64, depth: f64, elements: usize) -> f64 {
    let (ei, ga) = (m.youngs_modulus * depth.powi(3) / 12.0, shear_coefficient(m.poisson_ratio) * m.shear_modulus() * depth);
    let (rho_a, rho_i) = (m.density * depth, m.density * depth.powi(3) / 12.0);
    let h = length / elements as f64;
    // Dofs (w, θ) of nodes 1..=elements; node 0 is clamped.
    let n = 2 * elements;
    let mut k = vec![vec![0.0; n]; n];
    let mut mass = vec![0.0; n];
    for e in 0..elements {
        // Element dofs: w_a, θ_a, w_b, θ_b, index −1 for the clamped node.
        let idx = |node: usize, d: usize| if node == 0 { None } else { Some(2 * (node - 1) + d) };
        let dofs = [idx(e, 0), idx(e, 1), idx(e + 1, 0), idx(e + 1, 1)];
        let shear = [-1.0 / h, -0.5, 1.0 / h, -0.5];
        let bend = [0.0, -1.0 / h, 0.0, 1.0 / h];
        for a in 0..4 {
            for b in 0..4 {
                if let (Some(p), Some(q)) = (dofs[a], dofs[b]) {
                    k[p][q] += h * (ga * shear[a] * shear[b] + ei * bend[a] * bend[b]);
                }
            }
        }
        for (node, share) in [(e, 0.5), (e + 1, 0.5)] {
            if let (Some(w), Some(t)) = (idx(node, 0), idx(node, 1)) {
                mass[w] += share * rho_a * h;
                mass[t] += share * rho_i * h;
            }
        }
    }
    // Cholesky K = L Lᵀ.
    for j in 0..n {
        let d = (k[j][j] - (0..j).map(|p| k[j][p] * k[j][p]).sum::<f64>()).sqrt();
        k[j][j] = d;
        for i in j + 1..n {
            k[i][j] = (k[i][j] - (0..j).map(|p| k[i][p] * k[j][p]).sum::<f64>()) / d;
        }
    }
    let solve = |b: &mut Vec<f64>| {
        for i in 0..n {
            b[i] = (b[i] - (0..i).map(|p| k[i][p] * b[p]).sum::<f64>()) / k[i][i];
        }
        for i in (0..n).rev() {
            b[i] = (b[i] - (i + 1..n).map(|p| k[p][i] * b[p]).sum::<f64>()) / k[i][i];
        }
    };
    let mut x: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { 0.0 }).collect();
    let mut lambda = 0.0;
    for _ in 0..30 {
        let mut y: Vec<f64> = x.iter().zip(&mass).map(|(a, b)| a * b).collect();
        solve(&mut y);
        // x·M x / (y·M x) with y = K⁻¹ M x estimates 1/ω² … its inverse is ω².
        let xmx: f64 = x.iter().zip(&mass).map(|(a, b)| a * a * b).sum();
        let ymx: f64 = y.iter().zip(x.iter().zip(&mass)).map(|(a, (b, c))| a * b * c).sum();
        lambda = xmx / ymx;
        let norm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        x = y.into_iter().map(|v| v / norm).collect();
    }
    lambda.sqrt()
}

/// The first and last element of each row of a horizontal member (rows are the distinct z).
fn row_ends(model: &Model) -> (Vec<usize>, Vec<usize>) {
    let e = &model.elements;
    let mut rows_z: Vec<f64> = e.reference.iter().map(|p| p[1]).collect();
    rows_z.sort_by(f64::total_cmp);
    rows_z.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let (mut first, mut last) = (Vec::new(), Vec::new());
    for z in &rows_z {
        let row: Vec<usize> = (0..e.len()).filter(|&i| (e.reference[i][1] - z).abs() < 1e-9).collect();
        first.push(*row.iter().min_by(|&&a, &&b| e.reference[a][0].total_cmp(&e.reference[b][0])).unwrap());
        last.push(*row.iter().max_by(|&&a, &&b| e.reference[a][0].total_cmp(&e.reference[b][0])).unwrap());
    }
    (first, last)
}

/// A horizontal cantilever of `rows` element rows: the first element of every row clamped.
/// Returns the model, the law, the member and the effective span between the mean clamp line
/// and the mean last element of the rows.
fn cantilever(rows: usize) -> (Model, Vec<Box<dyn Interaction>>, BuiltMember, Vec<usize>, f64) {
    let mat = material(2e10, 0.2, 2400.0);
    let member = Member { name: "beam".into(), points: vec![[0.0, 0.0], [LENGTH, 0.0]], depth: DEPTH, rows };
    let built = member.build(&mut Layout::default());
    let mut model = disc_model(mat.clone(), &built.discs, &built.areas);
    model.plane = Plane::Stress;
    model.links = Links::build(&model.elements, 0.05);
    let (c1, c2) = calibrate(&mat, ElasticConstants { youngs_modulus: mat.youngs_modulus, poisson_ratio: mat.poisson_ratio }, Plane::Stress).expect("reachable");
    let (first, last) = row_ends(&model);
    let e = &model.elements;
    let mean_x = |set: &[usize]| set.iter().map(|&i| e.reference[i][0]).sum::<f64>() / set.len() as f64;
    let span = mean_x(&last) - mean_x(&first);
    for &i in &first {
        model.elements.prescribed[i] = dof::X | dof::Z | dof::ROT;
    }
    let mut law = pore(&model, c1, c2, Breakage::None);
    law.add_forces(&model, 0.0, &mut Dofs::zeros(model.elements.len()));
    (model, vec![Box::new(law)], built, last, span)
}

/// Relative error of the tip deflection against Timoshenko theory, and the span used.
fn deflection_error(rows: usize) -> (f64, f64, f64) {
    let (model, laws, _, tip, span) = cantilever(rows);
    let load = 1e3;
    let mut f = Dofs::zeros(model.elements.len());
    for &i in &tip {
        f.translation[i][1] = -load / tip.len() as f64;
    }
    let sol = statics::solve(&model, &laws, &f, 1e-10, 200_000);
    let measured = -tip.iter().map(|&i| sol.displacement.translation[i][1]).sum::<f64>() / tip.len() as f64;
    let reference = timoshenko_deflection(&model.materials[0], span, DEPTH, load);
    (relative(measured, reference), measured, reference)
}

/// Lowest frequency of the lattice cantilever: Rayleigh quotient after two inverse iterations
/// (K⁻¹ M applied to a uniform load) on the assembled operator.
fn frequency_error(rows: usize) -> (f64, f64, f64) {
    let (model, laws, _, _, span) = cantilever(rows);
    let e = &model.elements;
    let n = e.len();
    let mut x = Dofs::zeros(n);
    for xi in x.translation.iter_mut() {
        xi[1] = 1.0;
    }
    let apply_mass = |x: &Dofs| Dofs {
        translation: x.translation.iter().zip(&e.mass).map(|(v, m)| [v[0] * m, v[1] * m]).collect(),
        rotation: x.rotation.iter().zip(&e.inertia).map(|(v, i)| v * i).collect(),
    };
    for _ in 0..2 {
        x = statics::solve(&model, &laws, &apply_mass(&x), 1e-10, 200_000).displacement;
    }
    let mut kx = Dofs::zeros(n);
    for law in &laws {
        law.add_stiffness_product(&model, &x, &mut kx);
    }
    let omega = (x.dot(&kx) / x.dot(&apply_mass(&x))).sqrt();
    let reference = timoshenko_frequency(&model.materials[0], span, DEPTH, 200);
    (relative(omega, reference), omega / std::f64::consts::TAU, reference / std::f64::consts::TAU)
}

fn cantilever_deflection() -> Result<CaseResult> {
    let errors: Vec<f64> = ROW_SERIES.iter().map(|&r| deflection_error(r).0).collect();
    let (error, measured, reference) = deflection_error(ROWS);
    Ok(result(
        "pore.cantilever_deflection",
        "tip deflection (m) of a pore-spring cantilever (L = 10 m, depth 1 m, 12 element rows, E = 2e10 Pa, ν = 0.2, plane stress, c1, c2 calibrated) under an end load of 1 kN/m",
        "Timoshenko beam: P L³/(3EI) + P L/(k G A), Cowper k = 10(1+ν)/(12+11ν), L the span between the mean clamp and load lines",
        reference,
        measured,
        error,
        0.05,
        vec![("rows".into(), ROW_SERIES.iter().map(|&r| r as f64).collect()), ("error".into(), errors)],
    ))
}

fn cantilever_frequency() -> Result<CaseResult> {
    let errors: Vec<f64> = ROW_SERIES.iter().map(|&r| frequency_error(r).0).collect();
    let (error, measured, reference) = frequency_error(ROWS);
    Ok(result(
        "pore.cantilever_frequency",
        "first natural frequency (Hz) of the same cantilever (ρ = 2400 kg/m³, masses from the strip cells), Rayleigh quotient after inverse iteration on the assembled operator",
        "Timoshenko beam (200 finite elements, shear and rotary inertia), same span",
        reference,
        measured,
        error,
        0.05,
        vec![("rows".into(), ROW_SERIES.iter().map(|&r| r as f64).collect()), ("error".into(), errors)],
    ))
}

#[cfg(test)]
mod tests {
    use super::super::check;
    use super::*;

    #[test]
    fn timoshenko_reference_reaches_the_euler_bernoulli_limit_for_a_slender_beam() {
        let m = material(2e10, 0.2, 2400.0);
        let (l, h) = (10.0f64, 0.01f64);
        let euler = 1.875104068711961f64.powi(2) * (m.youngs_modulus * h * h / (12.0 * m.density * l.powi(4))).sqrt();
        let fe = timoshenko_frequency(&m, l, h, 200);
        assert!(relative(fe, euler) < 1e-4, "{fe} vs {euler}");
        // Converged in the element count for the stocky beam.
        let (a, b) = (timoshenko_frequency(&m, 10.0, 1.0, 200), timoshenko_frequency(&m, 10.0, 1.0, 400));
        assert!(relative(a, b) < 1e-5, "{a} vs {b}");
    }

    /// A reinforced member pulled apart: the concrete cracks first, the bars then carry (and
    /// yield at) 2 A_s f_y, and the member separates only when the bars rupture.
    #[test]
    fn a_reinforced_member_cracks_yields_and_separates_only_at_bar_rupture() {
        use crate::boundary::{BoundaryCondition, Prescription, TimeFunction};
        use crate::laws::element_springs::{ElementSpringParams, ElementSprings};
        use crate::laws::reinforcement::{BarSteel, Reinforcement};
        use crate::simulation::Simulation;
        let mut mat = material(3e10, 0.2, 2400.0);
        mat.tensile_strength = 3e6;
        let member = Member { name: "tie".into(), points: vec![[0.0, 0.0], [2.0, 0.0]], depth: 0.5, rows: 4 };
        let built = member.build(&mut Layout::default());
        let mut model = disc_model(mat.clone(), &built.discs, &built.areas);
        model.links = Links::build(&model.elements, 0.05);
        let bar_area = 2.5e-4;
        let steel = BarSteel { youngs_modulus: 2e11, yield_stress: 4e8, hardening: 0.01, rupture_strain: 0.05 };
        let bars: Vec<([u32; 2], f64)> = built.bars.iter().map(|b| ([b[0] as u32, b[1] as u32], bar_area)).collect();
        let (c1, c2) = calibrate(&mat, ElasticConstants { youngs_modulus: mat.youngs_modulus, poisson_ratio: mat.poisson_ratio }, Plane::Strain).unwrap();
        let laws: Vec<Box<dyn Interaction>> = vec![
            Box::new(ElementSprings::new(&model, ElementSpringParams { normal_stiffness: None, shear_ratio: 0.25, skin: 0.02 })),
            Box::new(pore(&model, c1, c2, Breakage::Brittle)),
            Box::new(Reinforcement::new(&model, steel, bars)),
        ];
        // Both ends hold every row, so that the bars of the offset outer row are anchored too.
        let (first, last) = row_ends(&model);
        let ids = |set: &[usize]| set.iter().map(|&i| i as u32).collect::<Vec<u32>>();
        let end = ids(&last);
        let conditions = vec![
            BoundaryCondition { group: "start".into(), elements: ids(&first), dofs: dof::X | dof::Z | dof::ROT, prescription: Prescription::Fixed },
            BoundaryCondition { group: "end".into(), elements: end.clone(), dofs: dof::X | dof::Z | dof::ROT, prescription: Prescription::Velocity(TimeFunction::Constant(0.2)) },
        ];
        let mut sim = Simulation::new(model, laws, conditions, [0.0, 0.0], 1.0).unwrap();
        sim.dt = 0.3 * sim.critical_step().dt_critical;
        // Local (non-viscous) damping: quasi-static without a drag on the part that moves away.
        sim.damping.local = 0.7;
        let yield_force = 2.0 * bar_area * steel.yield_stress;
        let (mut peak_before_crack, mut min_cracked_before_rupture, mut after_rupture) = (0.0f64, f64::INFINITY, f64::INFINITY);
        let mut ruptured_at = None;
        for step in 0..200_000u64 {
            sim.step().unwrap();
            // Pull on the end face, tension positive.
            let force: f64 = -end.iter().map(|&i| sim.forces.translation[i as usize][0]).sum::<f64>();
            let cracked = sim.broken[0] + sim.broken[1] > 0;
            let opening = 0.2 * sim.time;
            if !cracked {
                peak_before_crack = peak_before_crack.max(force);
            } else if ruptured_at.is_none() && opening > 2e-3 && opening < 5e-3 {
                min_cracked_before_rupture = min_cracked_before_rupture.min(force);
            }
            if ruptured_at.is_none() && force < 0.05 * yield_force && opening > 5e-3 {
                ruptured_at = Some(opening);
            }
            if let Some(at) = ruptured_at {
                if opening > at + 2e-3 {
                    after_rupture = force.abs();
                    break;
                }
            }
            assert!(step < 199_999, "no separation");
        }
        // The concrete cracks above the steel's yield force, the bars then hold at least their
        // yield force until they rupture, and the separated end piece carries nothing but its
        // own ringing (its inertia under the prescribed motion).
        assert!(peak_before_crack > yield_force, "cracking force {peak_before_crack} vs yield {yield_force}");
        assert!(min_cracked_before_rupture > 0.95 * yield_force, "cracked, before rupture: {min_cracked_before_rupture}");
        assert!(after_rupture < 1e-3 * yield_force, "after rupture: {after_rupture}");
        // Rupture needs the bar strain 5 % over one bar spacing (2r'): an opening of ~7 mm.
        let spacing = 2.0 / (2.0f64 / (2.0 * 0.5 / (4.0 * 3f64.sqrt()))).round();
        let at = ruptured_at.unwrap();
        assert!(at > 0.9 * steel.rupture_strain * spacing, "separated at an opening of {at} m");
    }

    #[test]
    fn pore_cantilever_deflection() {
        check("pore.cantilever_deflection");
    }
    #[test]
    fn pore_cantilever_frequency() {
        check("pore.cantilever_frequency");
    }
}
