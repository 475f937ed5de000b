//! Linear statics on the assembled operator: K u = f by conjugate gradients on the laws' stiffness
//! products (linearised about the current state), prescribed dofs held at zero, preconditioned by
//! the mass matrix so that translations and rotations are scaled alike. Used by the verification
//! cases and the structural-member checks, where a dynamic run to rest would take long.

use crate::laws::{Dofs, Interaction};
use crate::model::{dof, Model};

/// The solution and how it was reached.
pub struct StaticSolution {
    pub displacement: Dofs,
    pub iterations: usize,
    /// |f − K u| / |f| at the end.
    pub residual: f64,
}

fn mask(model: &Model, x: &mut Dofs) {
    for (i, &p) in model.elements.prescribed.iter().enumerate() {
        for (d, bit) in [dof::X, dof::Z].into_iter().enumerate() {
            if p & bit != 0 {
                x.translation[i][d] = 0.0;
            }
        }
        if p & dof::ROT != 0 {
            x.rotation[i] = 0.0;
        }
    }
}

fn product(model: &Model, laws: &[Box<dyn Interaction>], v: &Dofs, y: &mut Dofs) {
    y.fill_zero();
    for law in laws {
        law.add_stiffness_product(model, v, y);
    }
    mask(model, y);
}

/// Solve K u = `load` to the relative residual `tolerance` (at most `max_iterations`).
pub fn solve(model: &Model, laws: &[Box<dyn Interaction>], load: &Dofs, tolerance: f64, max_iterations: usize) -> StaticSolution {
    let e = &model.elements;
    let n = e.len();
    let precondition = |r: &Dofs, z: &mut Dofs| {
        for i in 0..n {
            z.translation[i] = [r.translation[i][0] / e.mass[i], r.translation[i][1] / e.mass[i]];
            z.rotation[i] = r.rotation[i] / e.inertia[i];
        }
    };
    let mut u = Dofs::zeros(n);
    let mut r = load.clone();
    mask(model, &mut r);
    let norm_f = r.dot(&r).sqrt();
    let mut z = Dofs::zeros(n);
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut kp = Dofs::zeros(n);
    let mut rz = r.dot(&z);
    let mut iterations = 0;
    let mut residual = if norm_f > 0.0 { 1.0 } else { 0.0 };
    while iterations < max_iterations && residual > tolerance {
        product(model, laws, &p, &mut kp);
        let alpha = rz / p.dot(&kp);
        u.axpy(alpha, &p);
        r.axpy(-alpha, &kp);
        precondition(&r, &mut z);
        let rz_new = r.dot(&z);
        for (a, b) in p.translation.iter_mut().zip(&z.translation) {
            *a = [b[0] + rz_new / rz * a[0], b[1] + rz_new / rz * a[1]];
        }
        for (a, b) in p.rotation.iter_mut().zip(&z.rotation) {
            *a = b + rz_new / rz * *a;
        }
        rz = rz_new;
        iterations += 1;
        residual = r.dot(&r).sqrt() / norm_f;
    }
    StaticSolution { displacement: u, iterations, residual }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::element_springs::{ElementSpringParams, ElementSprings};
    use crate::material::test_material;

    /// A chain of three touching discs pressed together, the first fixed: a spring series.
    #[test]
    fn a_spring_chain_under_an_end_force_stretches_by_f_over_k() {
        let mut m = Model::new(vec![test_material()]);
        for k in 0..3 {
            m.elements.push([1.999 * k as f64, 0.0], 1.0, 1.0, 0, 0, 1.0, 1.0);
        }
        m.elements.prescribed[0] = dof::X | dof::Z | dof::ROT;
        for i in 1..3 {
            m.elements.prescribed[i] = dof::Z | dof::ROT;
        }
        let mut law = ElementSprings::new(&m, ElementSpringParams { normal_stiffness: Some(100.0), shear_ratio: 0.0, skin: 0.1 });
        law.add_forces(&m, 0.0, &mut Dofs::zeros(3));
        let laws: Vec<Box<dyn Interaction>> = vec![Box::new(law)];
        let mut f = Dofs::zeros(3);
        f.translation[2] = [-5.0, 0.0];
        let s = solve(&m, &laws, &f, 1e-12, 100);
        assert!((s.displacement.translation[1][0] + 0.05).abs() < 1e-12 && (s.displacement.translation[2][0] + 0.1).abs() < 1e-12, "{:?}", s.displacement.translation);
    }
}
