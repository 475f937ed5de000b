//! Pore springs: the conventional Extended DEM of Meguro and Hakuno. A virtual medium in the
//! voids joins every *linked* pair (the model's [`Links`](crate::model::Links)) by a normal and a
//! tangential spring, k_n = c1 E l and k_t = c2 G l, in tension and in compression, in parallel
//! with the element springs.
//!
//! Kinematics are objective (total, corotational): with d = x_j − x_i, ρ = |d|, n = d/ρ and β the
//! angle the link has turned through since set-up,
//!   δ = ρ − L0 (opening, tension positive),
//!   s = L0 β − a_i ω_i − a_j ω_j (shear slip at the link's contact point),
//! where a_i = L0 r_i/(r_i + r_j) are the arms from the centres to that point (a_i = r_i for a
//! touching pair, the element-spring form r_i ω_i + r_j ω_j). A rigid rotation by any angle gives
//! δ = s = 0. The forces are −∂W/∂q of W = ½ k_n δ² + ½ k_t s², so pair forces are equal and
//! opposite, angular momentum is conserved, and the stiffness product is the exact Hessian.
//!
//! Breakage: a link fails in tension when its normal tensile force exceeds σ_t w l (w the link's
//! section), in shear when |f_s| > c w l − tan φ f_n (Mohr–Coulomb, f_n tension positive). Brittle
//! by default; with a fracture energy G_f the tensile force softens linearly from σ_t w l to zero
//! at the opening δ_u = 2 G_f / σ_t, so a link dissipates G_f w l whatever the element size, and
//! the link is Damaged meanwhile (damage scales the tensile and shear stiffness and the cohesion;
//! a closed crack carries full compression). A link under compression never fails in tension.

use rayon::prelude::*;

use super::{Dofs, Interaction, LawEnergy, LineSet, LinkFailure};
use crate::geom::{add, dot, norm, perp, scale, sub, Vec2};
use crate::material::{Material, Plane};
use crate::model::{FailureMode, LinkState, Links, Model};
use super::Breakage;

/// Settings of the pore-spring law: c1 and c2 per material.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PoreSpringParams {
    pub c1: Vec<f64>,
    pub c2: Vec<f64>,
    pub breakage: Breakage,
    /// The regions (indices) whose links carry pore springs: links with both elements inside;
    /// `None`: every link. Other links are left to other laws (e.g. soil under a frame).
    pub regions: Option<Vec<u32>>,
}

/// Effective isotropic constants of an assembly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticConstants {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
}

/// E and ν of a regular hexagonal assembly of pore springs k_n = c1 E l, k_t = c2 G l
/// (docs/theory.md): with κ = k_t/k_n, the 2-D Lamé constants are λ = √3/4 (k_n − k_t)/l and
/// μ = √3/4 (k_n + k_t)/l; plane stress E = 2√3 k_n(1+κ)/(3+κ), ν = (1−κ)/(3+κ); plane strain
/// E = √3 k_n (1+κ)(5−κ)/8, ν = (1−κ)/4.
pub fn hex_constants(c1: f64, c2: f64, material: &Material, plane: Plane) -> ElasticConstants {
    let kn = c1 * material.youngs_modulus;
    let kappa = c2 * material.shear_modulus() / kn;
    let s3 = 3f64.sqrt();
    match plane {
        Plane::Stress => ElasticConstants { youngs_modulus: 2.0 * s3 * kn * (1.0 + kappa) / (3.0 + kappa), poisson_ratio: (1.0 - kappa) / (3.0 + kappa) },
        Plane::Strain => ElasticConstants { youngs_modulus: s3 * kn * (1.0 + kappa) * (5.0 - kappa) / 8.0, poisson_ratio: (1.0 - kappa) / 4.0 },
    }
}

/// Poisson's ratios a regular hexagonal assembly can reach: (lower, upper], k_t/k_n from ∞ (or 5) to 0.
pub fn reachable_poisson(plane: Plane) -> (f64, f64) {
    match plane {
        Plane::Stress => (-1.0, 1.0 / 3.0),
        Plane::Strain => (-1.0, 0.25),
    }
}

/// c1, c2 that give a regular hexagonal assembly of `material` the target E and ν; an error
/// naming the reachable range when ν is out of reach.
pub fn calibrate(material: &Material, target: ElasticConstants, plane: Plane) -> Result<(f64, f64), String> {
    let (lo, hi) = reachable_poisson(plane);
    let nu = target.poisson_ratio;
    if !(nu > lo && nu <= hi) {
        let name = if plane == Plane::Stress { "plane stress" } else { "plane strain" };
        return Err(format!(
            "Poisson's ratio {nu} is out of reach of two-body pore springs on a hexagonal assembly in {name}: reachable {lo} < nu <= {hi:.4}"
        ));
    }
    if !(target.youngs_modulus > 0.0) {
        return Err(format!("target Young's modulus {} must be > 0", target.youngs_modulus));
    }
    let kappa = match plane {
        Plane::Stress => (1.0 - 3.0 * nu) / (1.0 + nu),
        Plane::Strain => 1.0 - 4.0 * nu,
    };
    let unit = hex_constants(1.0, kappa * material.youngs_modulus / material.shear_modulus(), material, plane);
    let c1 = target.youngs_modulus / unit.youngs_modulus;
    Ok((c1, kappa * c1 * material.youngs_modulus / material.shear_modulus()))
}

/// Everything fixed about one link at set-up.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct LinkConstants {
    kn: f64,
    kt: f64,
    arm: [f64; 2],
    length: f64,
    /// Unit direction at set-up.
    direction: Vec2,
    /// σ_t w l, c w l (N per model depth), tan φ.
    tension_cap: f64,
    cohesion_cap: f64,
    friction: f64,
    /// Opening at the tensile strength and at full softening (m); equal when brittle.
    opening_peak: f64,
    opening_final: f64,
}

#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct LinkResult {
    force_on_j: Vec2,
    moment_i: f64,
    moment_j: f64,
    /// Tension positive.
    normal_force: f64,
    shear_force: f64,
    /// Current (damaged) stiffnesses, for the stiffness product.
    kn: f64,
    kt: f64,
    rho: f64,
    normal: Vec2,
    elastic: f64,
    failure: Option<FailureMode>,
}

#[derive(serde::Serialize, serde::Deserialize)]
pub struct PoreSprings {
    name: LawName,
    params: PoreSpringParams,
    constants: Vec<LinkConstants>,
    /// The model's link pairs and states, kept for output.
    pairs: Vec<[u32; 2]>,
    state: Vec<LinkState>,
    /// Largest opening each link has reached (softening history).
    max_opening: Vec<f64>,
    results: Vec<LinkResult>,
    /// Whether each link carries a pore spring (both elements in the law's regions).
    carried: Vec<bool>,
    elastic: f64,
}

/// Links per parallel chunk; fixed so that sums come out the same for any thread count.
const CHUNK: usize = 1024;

/// Whether link k has a pore spring acting now: carried by the law and not broken.
fn acts(carried: &[bool], links: &Links, k: usize) -> bool {
    carried[k] && links.state[k] != LinkState::Broken
}

/// Series combination of the two halves of a link (equal to the value itself for one material).
fn series(a: f64, b: f64) -> f64 {
    if a + b > 0.0 {
        2.0 * a * b / (a + b)
    } else {
        0.0
    }
}

/// The stiffness and strength of one link's springs (N/m per model depth; Pa; tan φ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkSpring {
    pub kn: f64,
    pub kt: f64,
    pub tensile_strength: f64,
    pub cohesion: f64,
    pub friction: f64,
}

impl PoreSprings {
    pub fn new(model: &Model, params: PoreSpringParams) -> PoreSprings {
        let (e, l) = (&model.elements, model.depth);
        let inside = |i: u32| params.regions.as_ref().is_none_or(|r| r.contains(&e.region[i as usize]));
        let carried = model.links.pairs.iter().map(|p| p.iter().all(|&i| inside(i))).collect();
        let (c1, c2) = (params.c1.clone(), params.c2.clone());
        Self::with_springs(model, params, "pore_springs", carried, |_, i, j| {
            let (ma, mb) = (e.material[i] as usize, e.material[j] as usize);
            let (a, b) = (&model.materials[ma], &model.materials[mb]);
            LinkSpring {
                kn: series(c1[ma] * a.youngs_modulus, c1[mb] * b.youngs_modulus) * l,
                kt: series(c2[ma] * a.shear_modulus(), c2[mb] * b.shear_modulus()) * l,
                tensile_strength: a.tensile_strength.min(b.tensile_strength),
                cohesion: a.cohesion.min(b.cohesion),
                friction: a.friction_angle.min(b.friction_angle).to_radians().tan(),
            }
        })
    }

    /// The link springs of `spring(link, i, j)` on the links marked `carried`, under the name `name`:
    /// the pore springs, or another law on the same link mechanics (`laws::interface`).
    pub(crate) fn with_springs(model: &Model, params: PoreSpringParams, name: &'static str, carried: Vec<bool>, spring: impl Fn(usize, usize, usize) -> LinkSpring) -> PoreSprings {
        let e = &model.elements;
        let l = model.depth;
        let constants: Vec<LinkConstants> = model
            .links
            .pairs
            .iter()
            .enumerate()
            .map(|(k, &[i, j])| {
                let (i, j) = (i as usize, j as usize);
                let LinkSpring { kn, kt, tensile_strength, cohesion, friction } = spring(k, i, j);
                let length = model.links.length[k];
                let face = model.links.section[k] * l;
                let (ri, rj) = (e.radius[i], e.radius[j]);
                let tension_cap = tensile_strength * face;
                let opening_peak = tension_cap / kn;
                let opening_final = match params.breakage {
                    // Area under the linear softening law = G_f × face.
                    Breakage::Softening { fracture_energy } => opening_peak.max(2.0 * fracture_energy * face / tension_cap.max(f64::MIN_POSITIVE)),
                    _ => opening_peak,
                };
                LinkConstants {
                    kn,
                    kt,
                    arm: [length * ri / (ri + rj), length * rj / (ri + rj)],
                    length,
                    direction: scale(sub(e.reference[j], e.reference[i]), 1.0 / length),
                    tension_cap,
                    cohesion_cap: cohesion * face,
                    friction,
                    opening_peak,
                    opening_final,
                }
            })
            .collect();
        let n = constants.len();
        PoreSprings {
            name: LawName(name),
            params,
            constants,
            pairs: model.links.pairs.clone(),
            state: model.links.state.clone(),
            max_opening: vec![0.0; n],
            results: vec![LinkResult::default(); n],
            carried,
            elastic: 0.0,
        }
    }

    pub fn params(&self) -> &PoreSpringParams {
        &self.params
    }

    /// Damage 0..1 of each link (0 when brittle or never softened).
    pub fn damage(&self) -> Vec<f64> {
        self.constants.iter().zip(&self.max_opening).map(|(c, &m)| damage_at(c, m)).collect()
    }

    /// Tensile (positive) normal force and shear force of each link at the last evaluation.
    pub fn link_forces(&self) -> (Vec<f64>, Vec<f64>) {
        (self.results.iter().map(|r| r.normal_force).collect(), self.results.iter().map(|r| r.shear_force).collect())
    }
}

/// Damage after the largest opening `m`: 1 − f(m)/(k_n m) on the linear softening branch.
fn damage_at(c: &LinkConstants, m: f64) -> f64 {
    if m <= c.opening_peak || c.opening_final <= c.opening_peak {
        return if m > c.opening_peak { 1.0 } else { 0.0 };
    }
    if m >= c.opening_final {
        return 1.0;
    }
    let f = c.tension_cap * (c.opening_final - m) / (c.opening_final - c.opening_peak);
    1.0 - f / (c.kn * m)
}

/// Forces of one intact or damaged link; `max_opening` is its softening history, updated here.
fn link_forces(c: &LinkConstants, xi: Vec2, xj: Vec2, wi: f64, wj: f64, breakage: Breakage, max_opening: &mut f64) -> LinkResult {
    let d = sub(xj, xi);
    let rho = norm(d);
    let n = scale(d, 1.0 / rho);
    let t = perp(n);
    let opening = rho - c.length;
    // Angle the link turned through, taken in the turn nearest the elements' mean rotation so
    // that rotations beyond ±π stay continuous.
    let wrapped = (c.direction[0] * n[1] - c.direction[1] * n[0]).atan2(dot(c.direction, n));
    let tau = 2.0 * std::f64::consts::PI;
    let beta = wrapped + tau * ((0.5 * (wi + wj) - wrapped) / tau).round();
    let slip = c.length * beta - c.arm[0] * wi - c.arm[1] * wj;
    let mut failure = None;
    let damage = match breakage {
        Breakage::Softening { .. } => {
            *max_opening = max_opening.max(opening);
            damage_at(c, *max_opening)
        }
        _ => 0.0,
    };
    let kn = if opening > 0.0 { (1.0 - damage) * c.kn } else { c.kn };
    let kt = (1.0 - damage) * c.kt;
    let fnormal = kn * opening;
    let fshear = kt * slip;
    if breakage != Breakage::None {
        let tension = match breakage {
            Breakage::Softening { .. } => damage >= 1.0,
            _ => fnormal > c.tension_cap,
        };
        let cap = (1.0 - damage) * c.cohesion_cap - c.friction * fnormal;
        if tension {
            failure = Some(FailureMode::Tension);
        } else if fshear.abs() > cap {
            failure = Some(FailureMode::Shear);
        }
    }
    let force_on_j = add(scale(n, -fnormal), scale(t, -fshear * c.length / rho));
    LinkResult {
        force_on_j,
        moment_i: fshear * c.arm[0],
        moment_j: fshear * c.arm[1],
        normal_force: fnormal,
        shear_force: fshear,
        kn,
        kt,
        rho,
        normal: n,
        elastic: 0.5 * kn * opening * opening + 0.5 * kt * slip * slip,
        failure,
    }
}

/// The name the pore-spring law runs under ("pore_springs", or "interface" for footings on soil);
/// stored in a checkpoint as its text.
#[derive(Clone, Copy, Debug)]
struct LawName(&'static str);

impl serde::Serialize for LawName {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

impl<'de> serde::Deserialize<'de> for LawName {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<LawName, D::Error> {
        match <String as serde::Deserialize>::deserialize(d)?.as_str() {
            "pore_springs" => Ok(LawName("pore_springs")),
            "interface" => Ok(LawName("interface")),
            other => Err(<D::Error as serde::de::Error>::custom(format!("unknown pore-spring law name {other:?}"))),
        }
    }
}

impl Interaction for PoreSprings {
    fn saved(&self) -> super::SavedLawRef<'_> {
        super::SavedLawRef::PoreSprings(self)
    }

    fn name(&self) -> &'static str {
        self.name.0
    }

    fn add_forces(&mut self, model: &Model, _dt: f64, out: &mut Dofs) {
        let e = &model.elements;
        let links = &model.links;
        let (constants, breakage, carried) = (&self.constants, self.params.breakage, &self.carried);
        let sums: Vec<f64> = self
            .results
            .par_chunks_mut(CHUNK)
            .zip(self.max_opening.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(chunk, (results, history))| {
                let mut sum = 0.0;
                for (m, (res, h)) in results.iter_mut().zip(history.iter_mut()).enumerate() {
                    let k = chunk * CHUNK + m;
                    if !acts(carried, links, k) {
                        *res = LinkResult::default();
                        continue;
                    }
                    let [i, j] = links.pairs[k].map(|v| v as usize);
                    *res = link_forces(&constants[k], e.position[i], e.position[j], e.rotation[i], e.rotation[j], breakage, h);
                    sum += res.elastic;
                }
                sum
            })
            .collect();
        self.elastic = sums.iter().sum();
        let results = &self.results;
        out.translation
            .par_iter_mut()
            .zip(out.rotation.par_iter_mut())
            .enumerate()
            .for_each(|(el, (f, m))| {
                for slot in links.offset[el] as usize..links.offset[el + 1] as usize {
                    let k = links.link[slot] as usize;
                    if !acts(carried, links, k) {
                        continue;
                    }
                    let r = &results[k];
                    if links.pairs[k][0] as usize == el {
                        *f = sub(*f, r.force_on_j);
                        *m += r.moment_i;
                    } else {
                        *f = add(*f, r.force_on_j);
                        *m += r.moment_j;
                    }
                }
            });
    }

    fn energy(&self) -> LawEnergy {
        LawEnergy { elastic: self.elastic, ..Default::default() }
    }

    fn add_stiffness_product(&self, model: &Model, v: &Dofs, y: &mut Dofs) {
        for (k, &[i, j]) in model.links.pairs.iter().enumerate() {
            if !acts(&self.carried, &model.links, k) {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            let (c, r) = (&self.constants[k], &self.results[k]);
            let (n, rho) = (r.normal, r.rho);
            let t = perp(n);
            let g = sub(v.translation[j], v.translation[i]);
            let (gn, gt) = (dot(g, n), dot(g, t));
            let lever = c.length / rho;
            let dslip = lever * gt - c.arm[0] * v.rotation[i] - c.arm[1] * v.rotation[j];
            // Hessian of ½k_n δ² + ½k_t s²: material terms plus the geometric terms of the
            // normal force (k_n δ/ρ t t) and of the shear force turning with the link.
            let yd = add(
                add(scale(n, r.kn * gn), scale(t, r.normal_force / rho * gt + r.kt * lever * dslip)),
                scale(add(scale(n, gt), scale(t, gn)), -r.shear_force * lever / rho),
            );
            y.translation[j] = add(y.translation[j], yd);
            y.translation[i] = sub(y.translation[i], yd);
            y.rotation[i] -= r.kt * c.arm[0] * dslip;
            y.rotation[j] -= r.kt * c.arm[1] * dslip;
        }
    }

    fn max_pair_stiffness(&self, _model: &Model) -> f64 {
        self.constants.iter().zip(&self.carried).filter(|(_, &carried)| carried).map(|(c, _)| c.kn.max(c.kt)).fold(0.0, f64::max)
    }

    fn lines(&self, out: &mut LineSet) {
        for (k, r) in self.results.iter().enumerate().filter(|&(k, _)| self.carried[k]) {
            out.lines.push(self.pairs[k]);
            out.kind.push(0);
            out.normal_force.push(-r.normal_force);
            let damaged = damage_at(&self.constants[k], self.max_opening[k]) > 0.0;
            out.state.push(match self.state[k] {
                LinkState::Intact if damaged => LinkState::Damaged as i32,
                s => s as i32,
            });
        }
    }

    fn links_changed(&mut self, model: &Model) {
        self.state.clone_from(&model.links.state);
    }

    fn failed_links(&mut self, model: &Model, out: &mut Vec<LinkFailure>) {
        for (k, r) in self.results.iter().enumerate() {
            if let Some(mode) = r.failure {
                if model.links.state[k] != LinkState::Broken {
                    out.push(LinkFailure { link: k, mode });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::test_material;

    /// Two linked discs of radii 1 and 0.5 with a small gap; material with strengths.
    fn pair(breakage: Breakage) -> (Model, PoreSprings) {
        let mut mat = test_material();
        mat.tensile_strength = 1e5;
        mat.cohesion = 2e5;
        let mut m = Model::new(vec![mat]);
        m.elements.push([0.0, 0.0], 1.0, 1.0, 0, 0, 1000.0, 1.0);
        m.elements.push([1.2, 0.9], 0.5, 0.5, 0, 0, 1000.0, 1.0);
        m.links = Links::from_pairs(&m.elements, vec![[0, 1]]);
        let law = PoreSprings::new(&m, PoreSpringParams { c1: vec![1.0], c2: vec![0.5], breakage, regions: None });
        (m, law)
    }

    fn forces(m: &Model, law: &mut PoreSprings) -> Dofs {
        let mut f = Dofs::zeros(m.elements.len());
        law.add_forces(m, 0.0, &mut f);
        f
    }

    fn deform(m: &mut Model) {
        m.elements.position[1] = [1.3, 1.05];
        m.elements.position[0] = [0.01, -0.02];
        m.elements.rotation = vec![0.03, -0.05];
    }

    #[test]
    fn stiffness_product_is_the_derivative_of_the_forces() {
        let (mut m, mut law) = pair(Breakage::None);
        deform(&mut m);
        let f0 = forces(&m, &mut law);
        let v = Dofs { translation: vec![[0.3, -0.7], [0.4, 0.9]], rotation: vec![0.6, -0.2] };
        let mut kv = Dofs::zeros(2);
        law.add_stiffness_product(&m, &v, &mut kv);
        let h = 1e-7;
        let mut moved = m.clone();
        for i in 0..2 {
            moved.elements.position[i] = add(m.elements.position[i], scale(v.translation[i], h));
            moved.elements.rotation[i] = m.elements.rotation[i] + h * v.rotation[i];
        }
        let f1 = forces(&moved, &mut law);
        let scale_f = kv.dot(&kv).sqrt();
        for i in 0..2 {
            for d in 0..2 {
                let fd = -(f1.translation[i][d] - f0.translation[i][d]) / h;
                assert!((fd - kv.translation[i][d]).abs() < 1e-6 * scale_f, "dof {i},{d}: {fd} vs {}", kv.translation[i][d]);
            }
            let fd = -(f1.rotation[i] - f0.rotation[i]) / h;
            assert!((fd - kv.rotation[i]).abs() < 1e-6 * scale_f, "rot {i}: {fd} vs {}", kv.rotation[i]);
        }
    }

    #[test]
    fn forces_are_equal_opposite_and_keep_angular_momentum() {
        let (mut m, mut law) = pair(Breakage::None);
        deform(&mut m);
        let f = forces(&m, &mut law);
        let net = add(f.translation[0], f.translation[1]);
        let cross = |p: Vec2, q: Vec2| p[0] * q[1] - p[1] * q[0];
        let e = &m.elements;
        let moment = cross(e.position[0], f.translation[0]) + cross(e.position[1], f.translation[1]) + f.rotation[0] + f.rotation[1];
        let size = norm(f.translation[0]);
        assert!(size > 1e3 && norm(net) < 1e-12 * size && moment.abs() < 1e-12 * size, "net {net:?}, moment {moment}");
    }

    #[test]
    fn a_link_outside_the_law_s_regions_carries_no_pore_spring() {
        let (mut m, _) = pair(Breakage::Brittle);
        m.elements.region[1] = 1;
        let mut law = PoreSprings::new(&m, PoreSpringParams { c1: vec![1.0], c2: vec![0.5], breakage: Breakage::Brittle, regions: Some(vec![0]) });
        // Torn far beyond its strength: it would break if the law carried it.
        m.elements.position[1] = add(m.elements.reference[1], [0.5, 0.3]);
        let f = forces(&m, &mut law);
        assert!(f.translation.iter().all(|t| *t == [0.0, 0.0]) && f.rotation.iter().all(|r| *r == 0.0));
        let (mut failed, mut lines) = (Vec::new(), LineSet::default());
        law.failed_links(&m, &mut failed);
        law.lines(&mut lines);
        assert!(failed.is_empty() && lines.lines.is_empty() && law.max_pair_stiffness(&m) == 0.0 && law.energy().elastic == 0.0);
        // The same link inside the regions does.
        let mut law = PoreSprings::new(&m, PoreSpringParams { c1: vec![1.0], c2: vec![0.5], breakage: Breakage::Brittle, regions: Some(vec![0, 1]) });
        assert!(norm(forces(&m, &mut law).translation[1]) > 0.0);
        law.failed_links(&m, &mut failed);
        assert_eq!(failed.len(), 1);
    }

    #[test]
    fn a_rigid_rotation_beyond_half_a_turn_gives_no_force() {
        let (mut m, mut law) = pair(Breakage::Brittle);
        for angle in [0.5f64, 1.5707963267948966, 3.5, 7.0] {
            let (c, s) = (angle.cos(), angle.sin());
            let x = m.elements.reference[1];
            m.elements.position[1] = [c * x[0] - s * x[1], s * x[0] + c * x[1]];
            m.elements.rotation = vec![angle, angle];
            let f = forces(&m, &mut law);
            // Working force: a strain of 1e-3 of the link.
            let working = law.constants[0].kn * 1e-3 * law.constants[0].length;
            assert!(norm(f.translation[1]) < 1e-9 * working && f.rotation[0].abs() < 1e-9 * working, "angle {angle}: {:?}", f);
            let mut failed = Vec::new();
            law.failed_links(&m, &mut failed);
            assert!(failed.is_empty());
        }
    }

    #[test]
    fn compression_never_fails_in_tension_and_each_limit_is_where_it_should_be() {
        let (mut m, mut law) = pair(Breakage::Brittle);
        let c = law.constants[0];
        let dir = c.direction;
        let at = |opening: f64| add(m.elements.reference[0], scale(dir, c.length + opening));
        // Just below and above σ_t w l in tension.
        for (factor, expect) in [(0.999, None), (1.001, Some(FailureMode::Tension))] {
            m.elements.position[1] = at(factor * c.opening_peak);
            forces(&m, &mut law);
            assert_eq!(law.results[0].failure, expect, "tension at {factor} of the strength");
        }
        // A strong compression (100× the tensile strength's opening) is no tensile failure, and
        // friction raises the shear capacity.
        m.elements.position[1] = at(-100.0 * c.opening_peak);
        forces(&m, &mut law);
        assert_eq!(law.results[0].failure, None);
        // Shear: rotate disc 0 until |k_t s| passes c w l − tan φ f_n (f_n = 0 here).
        m.elements.position[1] = at(0.0);
        let slip_cap = c.cohesion_cap / c.kt;
        for (factor, expect) in [(0.999, None), (1.001, Some(FailureMode::Shear))] {
            m.elements.rotation[0] = factor * slip_cap / c.arm[0];
            forces(&m, &mut law);
            assert_eq!(law.results[0].failure, expect, "shear at {factor} of the cohesion");
        }
    }

    #[test]
    fn softening_dissipates_the_fracture_energy_over_the_face() {
        let gf = 50.0;
        let (mut m, mut law) = pair(Breakage::Softening { fracture_energy: gf });
        let c = law.constants[0];
        let face = m.links.section[0] * m.depth;
        // Open the link in small increments to the final opening; the work of the normal force.
        let steps = 20000;
        let mut work = 0.0;
        let mut last_force = 0.0;
        let mut damaged_seen = false;
        for k in 1..=steps + 10 {
            let opening = c.opening_final * k as f64 / steps as f64;
            m.elements.position[1] = add(m.elements.reference[0], scale(c.direction, c.length + opening));
            forces(&m, &mut law);
            let f = law.results[0].normal_force;
            work += 0.5 * (f + last_force) * c.opening_final / steps as f64;
            last_force = f;
            damaged_seen |= law.damage()[0] > 0.0 && law.damage()[0] < 1.0;
            if law.results[0].failure.is_some() {
                assert_eq!(law.results[0].failure, Some(FailureMode::Tension));
                break;
            }
        }
        assert!(damaged_seen);
        assert!(law.results[0].failure.is_some(), "link must fail at the final opening");
        assert!((work - gf * face).abs() < 1e-3 * gf * face, "dissipated {work} vs G_f w l = {}", gf * face);
        // Closing the crack again: full stiffness in compression.
        m.elements.position[1] = add(m.elements.reference[0], scale(c.direction, c.length - 1e-6));
        forces(&m, &mut law);
        assert!((law.results[0].normal_force + c.kn * 1e-6).abs() < 1e-9 * c.kn * 1e-6 + 1e-12);
    }

    #[test]
    fn calibration_inverts_the_closed_form_and_names_the_reachable_range() {
        let mat = test_material();
        for plane in [Plane::Strain, Plane::Stress] {
            for nu in [-0.5, 0.0, 0.1, 0.2, 0.25] {
                let target = ElasticConstants { youngs_modulus: 3e9, poisson_ratio: nu };
                let (c1, c2) = calibrate(&mat, target, plane).unwrap();
                let got = hex_constants(c1, c2, &mat, plane);
                assert!((got.youngs_modulus / 3e9 - 1.0).abs() < 1e-12 && (got.poisson_ratio - nu).abs() < 1e-12, "{plane:?} {nu}: {got:?}");
            }
        }
        let msg = calibrate(&mat, ElasticConstants { youngs_modulus: 1e9, poisson_ratio: 0.3 }, Plane::Strain).unwrap_err();
        assert!(msg.contains("0.3") && msg.contains("0.2500") && msg.contains("plane strain"), "{msg}");
        assert!(calibrate(&mat, ElasticConstants { youngs_modulus: 1e9, poisson_ratio: 0.3 }, Plane::Stress).is_ok());
    }
}
