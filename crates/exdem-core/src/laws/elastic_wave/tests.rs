use super::*;
use crate::model::{FailureMode, Links};
use crate::verify::wave::{block, material, xorshift, Packing};

fn random_field(n: usize, seed: u64, amplitude: f64) -> Vec<Vec2> {
    let mut rnd = xorshift(seed);
    (0..n).map(|_| [amplitude * rnd(), amplitude * rnd()]).collect()
}

#[test]
fn stiffness_product_is_minus_the_force_of_the_small_strain_law() {
    let mut model = block(material(0.3), Packing::Random, 0.4, 0.3, 0.03, 2).unwrap();
    let n = model.elements.len();
    let v = random_field(n, 9, 1e-3);
    for (gradient, form) in [(Gradient::Corrected, ForceForm::Conservative), (Gradient::Cell, ForceForm::Conservative), (Gradient::Corrected, ForceForm::Paper)] {
        let params = ElasticWaveParams { gradient, force: form, corotational: false, ..Default::default() };
        let mut law = ElasticWave::new(&model, params);
        let mut dv = Dofs::zeros(n);
        dv.translation = v.clone();
        let mut y = Dofs::zeros(n);
        law.add_stiffness_product(&model, &dv, &mut y);
        for i in 0..n {
            model.elements.position[i] = add(model.elements.reference[i], v[i]);
        }
        let mut f = Dofs::zeros(n);
        law.add_forces(&model, 0.0, &mut f);
        let scale = f.translation.iter().map(|&q| crate::geom::norm(q)).fold(0.0, f64::max);
        for i in 0..n {
            let diff = crate::geom::norm(add(y.translation[i], f.translation[i]));
            assert!(diff <= 1e-12 * scale, "{gradient:?} {form:?} element {i}: K v = {:?}, −f = {:?}", y.translation[i], f.translation[i]);
        }
        model.elements.position.clone_from(&model.elements.reference);
    }
}

#[test]
fn conservative_forces_are_minus_the_energy_gradient() {
    let mut model = block(material(0.25), Packing::Random, 0.3, 0.3, 0.03, 4).unwrap();
    let n = model.elements.len();
    let u = random_field(n, 3, 1e-4);
    for i in 0..n {
        model.elements.position[i] = add(model.elements.reference[i], u[i]);
    }
    for gradient in [Gradient::Corrected, Gradient::Cell] {
        let mut law = ElasticWave::new(&model, ElasticWaveParams { gradient, ..Default::default() });
        let mut f = Dofs::zeros(n);
        law.add_forces(&model, 0.0, &mut f);
        let h = 1e-9;
        for &i in &[0usize, n / 3, n / 2] {
            for c in 0..2 {
                let mut energy_at = |delta: f64| {
                    let mut m = model.clone();
                    m.elements.position[i][c] += delta;
                    let mut z = Dofs::zeros(n);
                    law.add_forces(&m, 0.0, &mut z);
                    law.energy().elastic
                };
                let slope = (energy_at(h) - energy_at(-h)) / (2.0 * h);
                assert!(
                    (slope + f.translation[i][c]).abs() <= 1e-5 * f.translation[i][c].abs().max(1e-3),
                    "{gradient:?} element {i} dof {c}: −dW/du = {}, f = {}",
                    -slope,
                    f.translation[i][c]
                );
            }
        }
    }
}

#[test]
fn an_element_left_with_collinear_links_becomes_pure_dem() {
    // Three elements in a row and one above the middle: the ends have one link each.
    let mut m = Model::new(vec![material(0.25)]);
    for p in [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]] {
        m.elements.push(p, 0.5, 1.0, 0, 0, 2000.0, 1.0);
    }
    m.links = Links::from_pairs(&m.elements, vec![[0, 1], [1, 2], [1, 3], [0, 3]]);
    let mut law = ElasticWave::new(&m, ElasticWaveParams::default());
    assert_eq!(law.stars().continuum, vec![true, true, false, true]);
    // Breaking 0–3 leaves 0 with one link; then 3 has only 1–3 and leaves too, and 1 is left
    // with the collinear pair 0–1–2... of which 2 is already out: the whole star collapses.
    m.links.break_link(3, FailureMode::Tension, 0.0);
    law.links_changed(&m);
    assert_eq!(law.stars().continuum, vec![false; 4]);
    let mut f = Dofs::zeros(4);
    m.elements.position[0][0] += 0.01;
    law.add_forces(&m, 0.0, &mut f);
    assert!(f.translation.iter().all(|q| *q == [0.0, 0.0]));
}

#[test]
fn parallel_forces_are_bit_identical_to_serial() {
    let mut model = block(material(0.3), Packing::Hexagonal, 2.0, 1.0, 0.01, 0).unwrap();
    let n = model.elements.len();
    assert!(n > 3 * CHUNK);
    let u = random_field(n, 5, 1e-5);
    for i in 0..n {
        model.elements.position[i] = add(model.elements.reference[i], u[i]);
    }
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut law = ElasticWave::new(&model, ElasticWaveParams::default());
            let mut f = Dofs::zeros(n);
            law.add_forces(&model, 0.0, &mut f);
            (f.translation, law.energy().elastic)
        })
    };
    assert_eq!(run(1), run(2));
}

/// A hexagonal block stretched by ε along x: σ_xx = (λ+2μ) ε on every link direction's normal
/// stress n·σn = (λ+2μ) ε cos²θ + λ ε sin²θ.
fn stretched_failures(tensile: f64, eps: f64, criterion: FailureCriterion) -> (Model, Vec<LinkFailure>) {
    strained_failures(tensile, [eps, 0.0], criterion)
}

/// Links failing under the strain [ε_xx, ε_zz] of a hexagonal block (shear strength out of reach).
fn strained_failures(tensile: f64, eps: [f64; 2], criterion: FailureCriterion) -> (Model, Vec<LinkFailure>) {
    let (model, _, out) = strained_law(tensile, eps, criterion, Breakage::Brittle);
    (model, out)
}

/// The block of `strained_failures`, its law after the failure check, and the failures.
fn strained_law(tensile: f64, eps: [f64; 2], criterion: FailureCriterion, breakage: Breakage) -> (Model, ElasticWave, Vec<LinkFailure>) {
    deformed_law([tensile, 1e12], [eps[0], 0.0, 0.0, eps[1]], ElasticWaveParams { breakage, criterion, corotational: false, ..Default::default() })
}

/// A hexagonal block of tensile strength and cohesion `strength` under x = (I + H) X, its law
/// after the failure check, and the failures.
fn deformed_law(strength: [f64; 2], h: [f64; 4], params: ElasticWaveParams) -> (Model, ElasticWave, Vec<LinkFailure>) {
    let mut mat = material(0.25);
    [mat.tensile_strength, mat.cohesion] = strength;
    let mut model = block(mat, Packing::Hexagonal, 0.3, 0.3, 0.03, 0).unwrap();
    for i in 0..model.elements.len() {
        let [x, z] = model.elements.reference[i];
        model.elements.position[i] = [x + h[0] * x + h[1] * z, z + h[2] * x + h[3] * z];
    }
    let mut law = ElasticWave::new(&model, params);
    let mut f = Dofs::zeros(model.elements.len());
    law.add_forces(&model, 0.0, &mut f);
    let mut out = Vec::new();
    law.failed_links(&model, &mut out);
    (model, law, out)
}

/// Shear u_z = γ x past the cohesion: the links along x (τ = σ_xz = μγ on their faces, no normal
/// traction) fail in shear, and with G_II each becomes a tangential cohesive crack that pulls its
/// elements along the face with F_0 = c L l, the side of the traction, and will have dissipated
/// G_II L l when it has slipped s_c = 2 G_II / c; without G_II they are brittle.
#[test]
fn shear_softening_cracks_start_at_the_cohesion_and_owe_the_mode_two_energy() {
    let m = material(0.25);
    let gamma = 1e-4;
    let tau = m.shear_modulus() * gamma;
    let shear_energy = 80.0;
    let params = |shear_fracture_energy| ElasticWaveParams { breakage: Breakage::Softening { fracture_energy: 50.0 }, shear_fracture_energy, criterion: FailureCriterion::Stress, corotational: false, ..Default::default() };
    let (model, mut law, out) = deformed_law([1e12, 0.99 * tau], [0.0, 0.0, gamma, 0.0], params(Some(shear_energy)));
    assert!(!out.is_empty() && out.iter().all(|f| f.mode == FailureMode::Shear));
    let at_separation = law.cracks.at_separation();
    assert_eq!(at_separation.len(), out.len());
    let mut f = vec![[0.0; 2]; model.elements.len()];
    law.cracks.add_forces(&model.elements.position, &mut f);
    for (failure, energy) in out.iter().zip(at_separation) {
        let [i, j] = model.links.pairs[failure.link].map(|v| v as usize);
        let d = sub(model.elements.reference[j], model.elements.reference[i]);
        assert!(d[1].abs() < 1e-9, "only the links along x fail, got {d:?}");
        let face = law.faces[failure.link].length * model.depth;
        assert!((energy - shear_energy * face).abs() < 1e-9 * shear_energy * face, "{energy} J vs G_II L l = {} J", shear_energy * face);
        // The element on the left is pulled up by the one on the right (σ_xz > 0), with c L l
        // along the face's tangent at the break (turned by γ), when it is its only crack.
        if out.iter().filter(|g| model.links.pairs[g.link].contains(&(i as u32))).count() == 1 {
            let (expect, now) = (0.99 * tau * face, sub(model.elements.position[j], model.elements.position[i]));
            let along = crate::geom::dot(f[i], perp(now)) / crate::geom::norm(now);
            assert!((along - expect * d[0].signum()).abs() < 1e-9 * expect && (crate::geom::norm(f[i]) - expect).abs() < 1e-9 * expect, "force on {i}: {:?}, {expect} N along perp(x_j − x_i)", f[i]);
        }
    }
    let (_, brittle, again) = deformed_law([1e12, 0.99 * tau], [0.0, 0.0, gamma, 0.0], params(None));
    assert_eq!(again.len(), out.len());
    assert!(brittle.cracks.at_separation().is_empty(), "no G_II: shear failures are brittle");
}

/// Uniaxial tension σ₁ along x just past f_t on a hexagonal block: the faces at 0° and ±60°
/// open as cohesive cracks that, when separated, will have dissipated G_f L |cos θ| l, their
/// length projected on a crack normal to σ₁ — not G_f L l σ_n/f_t, a quarter of it at 60°.
#[test]
fn softening_faces_dissipate_the_fracture_energy_of_their_projection_on_the_crack() {
    let m = material(0.25);
    let (lam, mu) = (m.lame_lambda(crate::material::Plane::Strain), m.shear_modulus());
    let eps = 1e-4;
    // ε_zz that leaves σ_zz = 0: σ₁ = σ_xx = (λ+2μ − λ²/(λ+2μ)) ε.
    let strain = [eps, -lam / (lam + 2.0 * mu) * eps];
    let sigma1 = (lam + 2.0 * mu) * strain[0] + lam * strain[1];
    let fracture_energy = 50.0;
    let (model, law, out) = strained_law(0.99 * sigma1, strain, FailureCriterion::Principal, Breakage::Softening { fracture_energy });
    assert_eq!(out.len(), model.links.len(), "every link is within 60° of σ₁");
    let at_separation = law.cracks.at_separation();
    assert_eq!(at_separation.len(), out.len());
    let mut inclined = 0;
    for (f, energy) in out.iter().zip(at_separation) {
        let [i, j] = model.links.pairs[f.link].map(|v| v as usize);
        let d = sub(model.elements.position[j], model.elements.position[i]);
        let cos = d[0].abs() / crate::geom::norm(d);
        let expect = fracture_energy * law.faces[f.link].length * model.depth * cos;
        assert!((energy - expect).abs() < 1e-9 * expect, "link at cos θ = {cos}: {energy} J vs G_f L |cos θ| l = {expect} J");
        inclined += (cos < 0.9) as usize;
    }
    assert!(inclined > 0, "the ±60° faces are among them");
}

#[test]
fn links_within_60_degrees_of_the_principal_stress_break_when_it_exceeds_the_strength() {
    let m = material(0.25);
    let (lam, mu) = (m.lame_lambda(crate::material::Plane::Strain), m.shear_modulus());
    let eps = 1e-4;
    // σ₁ = σ_xx = (λ+2μ)ε along the stretch; the hexagonal links lie at 0° and ±60° to it.
    let sigma1 = (lam + 2.0 * mu) * eps;
    let (model, out) = stretched_failures(0.99 * sigma1, eps, FailureCriterion::Principal);
    assert_eq!(out.len(), model.links.len(), "every link is within 60° of σ₁");
    assert!(out.iter().all(|f| f.mode == FailureMode::Tension));
    let (_, none) = stretched_failures(1.01 * sigma1, eps, FailureCriterion::Principal);
    assert!(none.is_empty());
    // Stretched along x and pressed along z: the ±60° faces, σ_xx/4 + 3σ_zz/4 < 0, stay.
    let strain = [eps, -eps];
    let sigma1 = (lam + 2.0 * mu) * strain[0] + lam * strain[1];
    let (model, out) = strained_failures(0.99 * sigma1, strain, FailureCriterion::Principal);
    assert!(!out.is_empty());
    for f in &out {
        let [i, j] = model.links.pairs[f.link];
        let d = sub(model.elements.reference[j as usize], model.elements.reference[i as usize]);
        assert!(d[1].abs() < 1e-9, "only the links along the stretch open, got {d:?}");
    }
}

#[test]
fn links_break_in_tension_where_the_normal_stress_exceeds_the_strength() {
    let m = material(0.25);
    let (lam, mu) = (m.lame_lambda(crate::material::Plane::Strain), m.shear_modulus());
    let eps = 1e-4;
    let along = (lam + 2.0 * mu) * eps;
    // Horizontal links carry (λ+2μ)ε, the ±60° links (λ+2μ)ε/4 + 3λε/4.
    let diagonal = 0.25 * along + 0.75 * lam * eps;
    let (model, out) = stretched_failures(0.5 * (along + diagonal), eps, FailureCriterion::Stress);
    assert!(!out.is_empty() && out.iter().all(|f| f.mode == FailureMode::Tension));
    for f in &out {
        let [i, j] = model.links.pairs[f.link];
        let d = sub(model.elements.reference[j as usize], model.elements.reference[i as usize]);
        assert!(d[1].abs() < 1e-9, "only horizontal links break, got {d:?}");
    }
    let (_, none) = stretched_failures(1.01 * along, eps, FailureCriterion::Stress);
    assert!(none.is_empty());
}

#[test]
fn a_broken_star_rebuilds_and_isolated_elements_become_dem() {
    let (mut model, out) = stretched_failures(0.0, 1e-4, FailureCriterion::Stress);
    for f in &out {
        model.links.break_link(f.link, f.mode, 0.0);
    }
    let mut law = ElasticWave::new(&model, ElasticWaveParams { breakage: Breakage::Brittle, ..Default::default() });
    law.links_changed(&model);
    // With every link broken no element keeps a star.
    assert_eq!(model.links.broken_count(), model.links.len());
    assert!(law.stars().continuum.iter().all(|c| !c));
}

/// Links of a hexagonal block under x = F X that fail on their own strain.
fn strain_failures(f: [f64; 4], tensile: f64, shear: f64) -> (Model, Vec<LinkFailure>) {
    let mut mat = material(0.25);
    mat.tensile_strength = tensile * mat.youngs_modulus;
    mat.cohesion = shear * mat.shear_modulus();
    let mut model = block(mat, Packing::Hexagonal, 0.3, 0.3, 0.03, 0).unwrap();
    for i in 0..model.elements.len() {
        let [x, z] = model.elements.reference[i];
        model.elements.position[i] = [f[0] * x + f[1] * z, f[2] * x + f[3] * z];
    }
    let params = ElasticWaveParams { breakage: Breakage::Brittle, criterion: FailureCriterion::Strain, ..Default::default() };
    let mut law = ElasticWave::new(&model, params);
    let mut out = Dofs::zeros(model.elements.len());
    law.add_forces(&model, 0.0, &mut out);
    let mut failed = Vec::new();
    law.failed_links(&model, &mut failed);
    (model, failed)
}

fn horizontal(model: &Model, f: &LinkFailure) -> bool {
    let [i, j] = model.links.pairs[f.link];
    (model.elements.reference[j as usize][1] - model.elements.reference[i as usize][1]).abs() < 1e-9
}

#[test]
fn links_break_on_their_strain() {
    // Stretch ε along x: horizontal links strain ε, the ±60° ones ε/4.
    let eps = 1e-3;
    let (model, out) = strain_failures([1.0 + eps, 0.0, 0.0, 1.0], 0.5 * eps, 1.0);
    assert!(!out.is_empty() && out.iter().all(|f| f.mode == FailureMode::Tension && horizontal(&model, f)));
    assert_eq!(out.len(), model.links.pairs.iter().filter(|&&[i, j]| (model.elements.reference[j as usize][1] - model.elements.reference[i as usize][1]).abs() < 1e-9).count());
    assert!(strain_failures([1.0 + eps, 0.0, 0.0, 1.0], 1.01 * eps, 1.0).1.is_empty());
    // Simple shear γ, rotated by 40° as a whole: the corotated tangential strain is γ/2 on the
    // horizontal links and γ/4 on the ±60° ones, whatever the rotation.
    let (g, (c, s)) = (1e-3, (40f64.to_radians().cos(), 40f64.to_radians().sin()));
    let f = [c, c * g - s, s, s * g + c];
    let (model, out) = strain_failures(f, 1.0, 0.375 * g);
    assert!(!out.is_empty() && out.iter().all(|f| f.mode == FailureMode::Shear && horizontal(&model, f)));
    assert!(strain_failures(f, 1.0, 0.51 * g).1.is_empty());
}

#[test]
fn disc_rotations_are_tied_to_the_continuum_rotation() {
    // A rigid rotation of the patch by φ with the discs left unturned strains the tie: every
    // continuum disc feels M = 4 μ_c A l φ towards the continuum; turned with it, nothing at all.
    // Without the tie a disc spun by contact shear met no resistance, and a footing rolled on the
    // soil discs as on rollers.
    let mut model = block(material(0.3), Packing::Random, 0.4, 0.3, 0.03, 5).unwrap();
    let n = model.elements.len();
    let phi: f64 = 1e-3;
    let (c, s) = (phi.cos(), phi.sin());
    for i in 0..n {
        let x = model.elements.reference[i];
        model.elements.position[i] = [c * x[0] - s * x[1], s * x[0] + c * x[1]];
    }
    for gradient in [Gradient::Corrected, Gradient::Cell] {
        let mut law = ElasticWave::new(&model, ElasticWaveParams { gradient, rotation_tie: 1.0, ..Default::default() });
        let mut f = Dofs::zeros(n);
        law.add_forces(&model, 0.0, &mut f);
        let tied = (0..n).filter(|&i| law.stars().continuum[i]).count();
        assert!(tied > n / 2);
        for i in (0..n).filter(|&i| law.stars().continuum[i]) {
            let expected = 4.0 * law.mu[i] * law.weight[i] * phi;
            assert!((f.rotation[i] - expected).abs() <= 1e-9 * expected, "{gradient:?} element {i}: M = {}, expected {expected}", f.rotation[i]);
        }
        model.elements.rotation.fill(phi);
        let mut f = Dofs::zeros(n);
        law.add_forces(&model, 0.0, &mut f);
        let scale = 4.0 * law.mu[0] * law.weight[0] * phi;
        assert!(f.rotation.iter().all(|m| m.abs() <= 1e-9 * scale), "{gradient:?}: moments under a rigid rotation");
        assert!(f.translation.iter().all(|q| crate::geom::norm(*q) <= 1e-9 * scale / 0.03), "{gradient:?}: forces under a rigid rotation");
        model.elements.rotation.fill(0.0);
    }
}

#[test]
fn the_rotation_tie_is_conservative() {
    // Forces and moments are −∂W/∂q of the stored energy, tie included.
    let mut model = block(material(0.25), Packing::Random, 0.3, 0.3, 0.03, 6).unwrap();
    let n = model.elements.len();
    let u = random_field(n, 5, 1e-4);
    let mut rnd = xorshift(11);
    for i in 0..n {
        model.elements.position[i] = add(model.elements.reference[i], u[i]);
        model.elements.rotation[i] = 3e-3 * rnd();
    }
    let mut law = ElasticWave::new(&model, ElasticWaveParams { rotation_tie: 1.0, ..Default::default() });
    let mut f = Dofs::zeros(n);
    law.add_forces(&model, 0.0, &mut f);
    let h = 1e-8;
    for &i in &[0usize, n / 3, n / 2] {
        let mut energy_at = |dx: f64, dr: f64| {
            let mut m = model.clone();
            m.elements.position[i][0] += dx;
            m.elements.rotation[i] += dr;
            let mut z = Dofs::zeros(n);
            law.add_forces(&m, 0.0, &mut z);
            law.energy().elastic
        };
        let (slope_x, slope_r) = ((energy_at(h, 0.0) - energy_at(-h, 0.0)) / (2.0 * h), (energy_at(0.0, h) - energy_at(0.0, -h)) / (2.0 * h));
        assert!((slope_x + f.translation[i][0]).abs() <= 1e-5 * f.translation[i][0].abs().max(1e-3), "element {i}: dW/dx {slope_x} vs f {}", f.translation[i][0]);
        assert!((slope_r + f.rotation[i]).abs() <= 1e-5 * f.rotation[i].abs().max(1e-3), "element {i}: dW/dθ {slope_r} vs M {}", f.rotation[i]);
    }
}
