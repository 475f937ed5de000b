//! Elastic-wave interaction (Suzuki–Hakuno, DESIGN §3.3): per-element strain degrees of freedom
//! b = div u and a = ½ rot u from a first-derivative stage over each element's star of links,
//! then forces from a second first-derivative stage.
//!
//! Stage 1 (both gradient variants) is ∇u_i = Σ_j (u_j − u_i) ⊗ g_ij with
//! g_ij = K_i⁻¹ d_ij, K_i = Σ_j d_ij ⊗ d_ij (corrected: exact for linear fields on any star), or
//! g_ij = c_i d_ij / ρ_ij², c_i = 2/m_i (the paper's normalised sum of one-sided differences, so
//! b_i = c_i Σ (u_j − u_i)·n_ij/ρ_ij and a_i = ½ c_i Σ (u_j − u_i)·t_ij/ρ_ij).
//!
//! Stage 2: the paper's gradient form f_i = A_i l Σ_j [M_i (b_j − b_i) g_ij + 2 μ_i (a_j − a_i) J g_ij]
//! (eq. 7 with ΔA_i = c_i A_i, J the +90° turn, M = λ+2μ or E), or the conservative stress form
//! f_i = Σ_j (A_i l P_i g_ij − A_j l P_j g_ji), the exact −∂W/∂u_i of W = Σ A_i l ψ(ε_i).
//!
//! Corotational kinematics: F_i = I + ∇u_i = R_i U_i (polar decomposition), ε_i = U_i − I,
//! σ̃_i = λ_i tr ε_i I + 2 μ_i ε_i, P_i = R_i σ̃_i (Biot stress pushed by R, the exact derivative of
//! ψ(U − I) with respect to F), so rigid rotations of any size produce no force.
//!
//! Hourglass control: W_hg = ½ Σ_i Σ_j k_ij |e_ij|², e_ij = (x_j − x_i) − F_i d_ij, the non-affine
//! part of the link's relative displacement; it vanishes for every homogeneous deformation.

mod cohesive;
mod star;

use rayon::prelude::*;

use super::{Breakage, Dofs, Interaction, LawEnergy, LineSet, LinkFailure};
use crate::geom::{add, norm, perp, scale, sub, Vec2};
use crate::model::{FailureMode, Model};
use cohesive::CohesiveCracks;
pub use star::Stars;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gradient {
    /// g_ij = K_i⁻¹ d_ij.
    Corrected,
    /// The corrected gradient averaged over the element's power cell: ∇u_i = (1/A_i) ∮ u ⊗ n ds
    /// with u on each face from the corrected gradients of both elements. Exact for linear
    /// fields, and the faces are shared, so a uniform stress puts no force on an interior element.
    Cell,
    /// g_ij = c_i d_ij / ρ_ij² (the paper's sum of one-sided differences).
    Paper,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceForm {
    /// Pair forces from each element's stress: equal and opposite, energy-consistent.
    Conservative,
    /// The paper's eq. 7: forces from the gradients of b and a.
    Paper,
}

/// The modulus multiplying ∇b in the paper form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperModulus {
    /// λ + 2μ, what the 2-D Navier equation gives.
    PWave,
    /// E, as the paper writes (equal to λ+2μ only for ν = 0).
    Young,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ElasticWaveParams {
    pub gradient: Gradient,
    pub force: ForceForm,
    pub modulus: PaperModulus,
    /// Hourglass coefficient α: W_hg,i = α μ_i A_i l Σ_j |e_ij|² / tr K_i.
    pub hourglass: f64,
    /// Polar decomposition per element (large rotations); false: small-strain kinematics.
    pub corotational: bool,
    /// c_i = 2/m_i in the paper gradient; false: c_i = 1, the literal sum of eq. 6.
    pub normalise: bool,
    /// Whether links break on `criterion`, and how: brittle, or (tension) softening into a
    /// cohesive crack that dissipates G_f per unit face (see `cohesive`); shear failure is brittle.
    pub breakage: Breakage,
    /// What a link fails on.
    pub criterion: FailureCriterion,
    /// The regions (indices) whose elements form the continuum; `None`: every element. Links to
    /// elements outside are left to other laws (e.g. a frame of pore springs standing on soil).
    pub regions: Option<Vec<u32>>,
}

impl Default for ElasticWaveParams {
    fn default() -> Self {
        ElasticWaveParams {
            gradient: Gradient::Cell,
            force: ForceForm::Conservative,
            modulus: PaperModulus::PWave,
            hourglass: DEFAULT_HOURGLASS,
            corotational: true,
            normalise: true,
            breakage: Breakage::None,
            criterion: FailureCriterion::Principal,
            regions: None,
        }
    }
}

/// The link failure criterion of the elastic-wave law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FailureCriterion {
    /// The mean stress of the two elements on the link's plane against the weaker material's
    /// tensile strength and Mohr–Coulomb shear strength.
    Stress,
    /// The link's own strain against the weaker material's strength over its modulus: tension
    /// when (|x_j − x_i| − L0)/L0 exceeds f_t/E, shear when the tangential part of the corotated
    /// relative displacement over L0 exceeds c/G.
    Strain,
    /// The mean stress of the two elements, tension on its largest principal stress: a link
    /// fails when σ₁ exceeds the tensile strength and the link is within 60° of σ₁'s direction,
    /// so a crack normal to σ₁ cuts every face it must (on a hexagonal lattice also the faces at
    /// 30° to it); shear as `Stress`.
    Principal,
}

/// Default hourglass coefficient α (see docs/theory.md: lifts the odd–even modes, changes wave
/// speeds at order (kd)²).
pub const DEFAULT_HOURGLASS: f64 = 0.1;

/// What stage 2 reads of every neighbour, packed in one cache line.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Kinematics {
    /// ∇u = F − I as [xx, xz, zx, zz], H_ab = ∂u_a/∂X_b.
    grad: [f64; 4],
    /// First Piola stress P = R σ̃ (Pa), same layout.
    piola: [f64; 4],
}

/// What the paper form reads of every neighbour besides the kinematics.
#[derive(Clone, Copy, Debug, Default)]
struct Local {
    rotation: [f64; 2],
    b: f64,
    a: f64,
}

/// Strain state of one element (computed on request from the last stage 1).
#[derive(Clone, Copy, Debug, Default)]
pub struct ElementState {
    /// cos and sin of the polar rotation.
    pub rotation: [f64; 2],
    /// Volume change b and rotation a (the polar angle when corotational).
    pub b: f64,
    pub a: f64,
    /// Strain and stress in global axes, [xx, zz, xz] (tensor shear).
    pub strain: [f64; 3],
    pub stress: [f64; 3],
    /// A_i l ψ(ε_i) (J per model depth).
    pub energy: f64,
}

/// Elements per parallel chunk; fixed so that sums come out the same for any thread count.
const CHUNK: usize = 1024;

pub struct ElasticWave {
    params: ElasticWaveParams,
    stars: Stars,
    /// The face of each link (cell gradient only).
    faces: Vec<crate::power::Face>,
    /// A_i l.
    weight: Vec<f64>,
    lambda: Vec<f64>,
    mu: Vec<f64>,
    /// The modulus of the paper form per element.
    paper_modulus: Vec<f64>,
    /// Cracks carrying cohesive traction (softening only).
    cracks: CohesiveCracks,
    /// Tensile strength, cohesion (Pa) and tan φ per element.
    strength: Vec<[f64; 3]>,
    young: Vec<f64>,
    /// Elements whose b, a and stress are held at zero (the paper's boundary element in eq. 9).
    held: Vec<bool>,
    work: Work,
    elastic: f64,
    /// Buffers of the stiffness product, kept so that stiffness-proportional damping, which needs
    /// the product every step, allocates nothing in the step loop.
    product_scratch: std::sync::Mutex<(Work, Vec<Vec2>)>,
}

/// The per-element state of one force evaluation.
#[derive(Default)]
struct Work {
    kin: Vec<Kinematics>,
    local: Vec<Local>,
    /// The gradient H_i the stress comes from (the star gradient, or the cell gradient).
    cell: Vec<[f64; 4]>,
    /// Cell gradient only: the corrected gradient G_i (stage 1a) and the adjoint T_i = ∂W/∂G_i
    /// (stage 2a).
    corrected: Vec<[f64; 4]>,
    adjoint: Vec<[f64; 4]>,
}

impl Work {
    fn resize(&mut self, n: usize, cell: bool) {
        self.kin.resize(n, Kinematics::default());
        self.local.resize(n, Local::default());
        self.cell.resize(n, [0.0; 4]);
        let m = if cell { n } else { 0 };
        for v in [&mut self.corrected, &mut self.adjoint] {
            v.resize(m, [0.0; 4]);
        }
    }
}

/// R T Rᵀ for a symmetric T = [xx, zz, xz], R the rotation by (cos, sin).
fn rotate_symmetric(t: [f64; 3], [c, s]: [f64; 2]) -> [f64; 3] {
    let (cc, ss, cs) = (c * c, s * s, c * s);
    [cc * t[0] - 2.0 * cs * t[2] + ss * t[1], ss * t[0] + 2.0 * cs * t[2] + cc * t[1], cs * (t[0] - t[1]) + (cc - ss) * t[2]]
}

#[inline]
fn mat_vec(m: &[f64; 4], v: Vec2) -> Vec2 {
    [m[0] * v[0] + m[1] * v[1], m[2] * v[0] + m[3] * v[1]]
}

/// a + v ⊗ w, row-major [xx, xz, zx, zz].
#[inline]
fn add_outer(a: [f64; 4], v: Vec2, w: Vec2) -> [f64; 4] {
    [a[0] + v[0] * w[0], a[1] + v[0] * w[1], a[2] + v[1] * w[0], a[3] + v[1] * w[1]]
}

/// A B (`transpose`: A Bᵀ).
#[inline]
fn mat_mul(a: &[f64; 4], b: &[f64; 4], transpose: bool) -> [f64; 4] {
    let b = if transpose { [b[0], b[2], b[1], b[3]] } else { *b };
    [a[0] * b[0] + a[1] * b[2], a[0] * b[1] + a[1] * b[3], a[2] * b[0] + a[3] * b[2], a[2] * b[1] + a[3] * b[3]]
}

impl ElasticWave {
    pub fn new(model: &Model, params: ElasticWaveParams) -> ElasticWave {
        let e = &model.elements;
        let n = e.len();
        let mat = |i: usize| model.material_of(i);
        let lambda: Vec<f64> = (0..n).map(|i| mat(i).lame_lambda(model.plane)).collect();
        let mu: Vec<f64> = (0..n).map(|i| mat(i).shear_modulus()).collect();
        let paper_modulus = (0..n)
            .map(|i| match params.modulus {
                PaperModulus::PWave => lambda[i] + 2.0 * mu[i],
                PaperModulus::Young => mat(i).youngs_modulus,
            })
            .collect();
        let softening = matches!(params.breakage, Breakage::Softening { .. });
        let faces = if params.gradient == Gradient::Cell || softening {
            let inside: Vec<bool> = (0..n).map(|i| params.regions.as_ref().is_none_or(|r| r.contains(&e.region[i]))).collect();
            crate::power::faces(model, &inside)
        } else {
            Vec::new()
        };
        let stars = Stars::build(model, &params, &mu, &faces);
        let mut work = Work::default();
        work.resize(n, params.gradient == Gradient::Cell);
        let strength = (0..n).map(|i| [mat(i).tensile_strength, mat(i).cohesion, mat(i).friction_coefficient()]).collect();
        let cracks = CohesiveCracks::new(match params.breakage {
            Breakage::Softening { fracture_energy } => fracture_energy,
            _ => 0.0,
        });
        ElasticWave {
            cracks,
            strength,
            young: (0..n).map(|i| mat(i).youngs_modulus).collect(),
            weight: (0..n).map(|i| e.area[i] * model.depth).collect(),
            stars,
            faces,
            params,
            lambda,
            mu,
            paper_modulus,
            held: vec![false; n],
            work,
            elastic: 0.0,
            product_scratch: Default::default(),
        }
    }

    pub fn params(&self) -> &ElasticWaveParams {
        &self.params
    }

    pub fn stars(&self) -> &Stars {
        &self.stars
    }

    /// Strain state of every element at the last force evaluation.
    pub fn state(&self) -> Vec<ElementState> {
        (0..self.weight.len()).map(|i| self.element_state(i)).collect()
    }

    /// Hold b, a and the stress of these elements at zero (a boundary element of the paper).
    pub fn hold_strain(&mut self, elements: &[u32]) {
        for &i in elements {
            self.held[i as usize] = true;
        }
    }

    /// Polar rotation, strain, stress and energy of element i with displacement gradient h.
    #[inline(always)]
    fn constitutive(&self, i: usize, h: [f64; 4], corotational: bool, angle: bool) -> (Kinematics, ElementState) {
        let (rot, eps, a) = if corotational {
            // tan θ = (F_zx − F_xz) / (F_xx + F_zz) makes Rᵀ F symmetric.
            let (y, x) = (h[2] - h[1], 2.0 + h[0] + h[3]);
            let norm = (x * x + y * y).sqrt();
            let (c, s) = (x / norm, y / norm);
            // U = Rᵀ F − I, symmetric by construction of θ; computed from H to keep small strains exact.
            let uxx = c * h[0] + s * h[2] + (c - 1.0);
            let uzz = -s * h[1] + c * h[3] + (c - 1.0);
            let uxz = 0.5 * ((c * h[1] + s * (1.0 + h[3])) + (-s * (1.0 + h[0]) + c * h[2]));
            ([c, s], [uxx, uzz, uxz], if angle { s.atan2(c) } else { 0.0 })
        } else {
            ([1.0, 0.0], [h[0], h[3], 0.5 * (h[1] + h[2])], 0.5 * (h[2] - h[1]))
        };
        let (lam, mu) = (self.lambda[i], self.mu[i]);
        let tr = eps[0] + eps[1];
        let sig = [lam * tr + 2.0 * mu * eps[0], lam * tr + 2.0 * mu * eps[1], 2.0 * mu * eps[2]];
        let [c, s] = rot;
        let kin = Kinematics { grad: h, piola: [c * sig[0] - s * sig[2], c * sig[2] - s * sig[1], s * sig[0] + c * sig[2], s * sig[2] + c * sig[1]] };
        let state = ElementState {
            rotation: rot,
            b: tr,
            a,
            strain: rotate_symmetric(eps, rot),
            stress: rotate_symmetric(sig, rot),
            energy: 0.5 * self.weight[i] * (sig[0] * eps[0] + sig[1] * eps[1] + 2.0 * sig[2] * eps[2]),
        };
        (kin, state)
    }

    fn active(&self, i: usize) -> bool {
        !self.held[i] && self.stars.continuum[i]
    }

    /// Strain state of element i at the last force evaluation.
    fn element_state(&self, i: usize) -> ElementState {
        if self.active(i) {
            self.constitutive(i, self.work.cell[i], self.params.corotational, true).1
        } else {
            ElementState { rotation: [1.0, 0.0], ..ElementState::default() }
        }
    }

    /// G_i = Σ_j (u_j − u_i) ⊗ g_ij, the one-ring gradient of stage 1.
    #[inline(always)]
    fn star_gradient(&self, i: usize, u: &impl Fn(usize) -> Vec2) -> [f64; 4] {
        let stars = &self.stars;
        let ui = u(i);
        stars.slots(i).fold([0.0; 4], |h, s| add_outer(h, sub(u(stars.neighbour[s] as usize), ui), stars.g[s]))
    }

    /// Stage 1: ∇u, polar rotation, b, a and stress of every element for displacements `u`;
    /// returns the stored energy Σ A_i l ψ(ε_i).
    ///
    /// Cell gradient, in two passes: G_i of every element, then
    /// H_i = Σ_j (u_j − u_i + G_j (m_ij − X_j)) ⊗ L_ij n_ij / (2 A_i) + G_i C_i, which is
    /// (1/A_i) ∮ u ⊗ n ds with u on a shared face the mean of both elements' linear
    /// reconstructions at its midpoint, and on the rest of the cell boundary (surface, cracks) the
    /// element's own; C_i makes it exact for linear fields whatever the cell.
    fn strain_stage(&self, u: &(impl Fn(usize) -> Vec2 + Sync), corotational: bool, work: &mut Work) -> f64 {
        let stars = &self.stars;
        let angle = self.params.force == ForceForm::Paper;
        let cell = self.params.gradient == Gradient::Cell;
        if cell {
            work.corrected.par_chunks_mut(CHUNK).enumerate().for_each(|(chunk, out)| {
                for (k, g) in out.iter_mut().enumerate() {
                    let i = chunk * CHUNK + k;
                    *g = if self.active(i) { self.star_gradient(i, u) } else { [0.0; 4] };
                }
            });
        }
        let corrected = &work.corrected;
        let parts: Vec<f64> = work
            .kin
            .par_chunks_mut(CHUNK)
            .zip(work.local.par_chunks_mut(CHUNK))
            .zip(work.cell.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(chunk, ((kin, out), cell_out))| {
                let mut energy = 0.0;
                for (k, ((kn, lo), hc)) in kin.iter_mut().zip(out.iter_mut()).zip(cell_out.iter_mut()).enumerate() {
                    let i = chunk * CHUNK + k;
                    if !self.active(i) {
                        *kn = Kinematics::default();
                        *lo = Local { rotation: [1.0, 0.0], b: 0.0, a: 0.0 };
                        *hc = [0.0; 4];
                        continue;
                    }
                    let (g, h) = if cell {
                        let ui = u(i);
                        let g = corrected[i];
                        let mut h = mat_mul(&g, &stars.c[i], false);
                        for s in stars.slots(i) {
                            let j = stars.neighbour[s] as usize;
                            let v = add(sub(u(j), ui), mat_vec(&corrected[j], stars.rho[s]));
                            h = add_outer(h, v, stars.w[s]);
                        }
                        (g, h)
                    } else {
                        let g = self.star_gradient(i, u);
                        (g, g)
                    };
                    let (kinematics, st) = self.constitutive(i, h, corotational, angle);
                    *kn = Kinematics { grad: g, piola: kinematics.piola };
                    *hc = h;
                    *lo = Local { rotation: st.rotation, b: st.b, a: st.a };
                    energy += st.energy;
                }
                energy
            })
            .collect();
        parts.iter().sum()
    }

    /// Stage 2: add the forces of the strain state to `out`; returns the hourglass energy.
    ///
    /// Conservative form, cell gradient: with Π_i = A_i l P_i,
    /// T_i = ∂W/∂G_i = Π_i C_iᵀ − A_i l Σ_j (P_j L_ij n_ij / (2 A_i)) ⊗ (m_ij − X_i) (stage 2a), and
    /// f_i = Σ_j [½ l L_ij (P_i + P_j) n_ij + T_i g_ij − T_j g_ji]: the mean traction on each face
    /// plus the reaction through the corrected gradients. A uniform P on a closed cell with
    /// Σ L (m − X) ⊗ n = A I gives T = 0 and Σ L n = 0: no force.
    fn force_stage(&self, u: &(impl Fn(usize) -> Vec2 + Sync), work: &mut Work, out: &mut [Vec2]) -> f64 {
        let stars = &self.stars;
        let (form, alpha) = (self.params.force, self.params.hourglass);
        let cell = self.params.gradient == Gradient::Cell && form == ForceForm::Conservative;
        let kin = &work.kin;
        if cell {
            work.adjoint.par_chunks_mut(CHUNK).enumerate().for_each(|(chunk, out)| {
                for (k, t) in out.iter_mut().enumerate() {
                    let i = chunk * CHUNK + k;
                    let mut acc = mat_mul(&kin[i].piola, &stars.c[i], true);
                    for s in stars.slots(i) {
                        let pw = mat_vec(&kin[stars.neighbour[s] as usize].piola, stars.w[s]);
                        acc = add_outer(acc, [-pw[0], -pw[1]], stars.r[s]);
                    }
                    *t = acc.map(|v| v * self.weight[i]);
                }
            });
        }
        let (local, adjoint) = (&work.local, &work.adjoint);
        let parts: Vec<f64> = out
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(chunk, out)| {
                let mut hourglass = 0.0;
                for (k, f) in out.iter_mut().enumerate() {
                    let i = chunk * CHUNK + k;
                    let (si, ki) = (&local[i], &kin[i]);
                    let (wi, ui) = (self.weight[i], u(i));
                    let mut fi = [0.0; 2];
                    for s in stars.slots(i) {
                        let j = stars.neighbour[s] as usize;
                        let kj = &kin[j];
                        let g = stars.g[s];
                        match form {
                            ForceForm::Conservative if cell => {
                                let p = [ki.piola[0] + kj.piola[0], ki.piola[1] + kj.piola[1], ki.piola[2] + kj.piola[2], ki.piola[3] + kj.piola[3]];
                                let traction = scale(mat_vec(&p, stars.w[s]), wi);
                                let reaction = sub(mat_vec(&adjoint[i], g), mat_vec(&adjoint[j], stars.g_reverse[s]));
                                fi = add(fi, add(traction, reaction));
                            }
                            ForceForm::Conservative => {
                                let gj = stars.g_reverse[s];
                                let (pi, pj) = (mat_vec(&ki.piola, g), mat_vec(&kj.piola, gj));
                                fi = add(fi, sub(scale(pi, wi), scale(pj, self.weight[j])));
                            }
                            ForceForm::Paper => {
                                let (sj, [c, sn]) = (&local[j], si.rotation);
                                let gr = [c * g[0] - sn * g[1], sn * g[0] + c * g[1]];
                                let p = self.paper_modulus[i] * (sj.b - si.b);
                                let q = 2.0 * self.mu[i] * (sj.a - si.a);
                                fi = add(fi, scale(add(scale(gr, p), scale(perp(gr), q)), wi));
                            }
                        }
                        if alpha > 0.0 {
                            let (d, du) = (stars.d[s], sub(u(j), ui));
                            let ei = sub(du, mat_vec(&ki.grad, d));
                            let ej = sub(du, mat_vec(&kj.grad, d));
                            let (hi, hj) = (stars.k_hourglass[i], stars.k_hourglass[j]);
                            fi = add(fi, add(scale(ei, hi), scale(ej, hj)));
                            hourglass += 0.5 * hi * (ei[0] * ei[0] + ei[1] * ei[1]);
                        }
                    }
                    *f = add(*f, fi);
                }
                hourglass
            })
            .collect();
        parts.iter().sum()
    }
}

impl Interaction for ElasticWave {
    fn name(&self) -> &'static str {
        "elastic_wave"
    }

    fn add_forces(&mut self, model: &Model, _dt: f64, out: &mut Dofs) {
        let e = &model.elements;
        let u = |i: usize| sub(e.position[i], e.reference[i]);
        let mut work = std::mem::take(&mut self.work);
        let stored = self.strain_stage(&u, self.params.corotational, &mut work);
        let hourglass = self.force_stage(&u, &mut work, &mut out.translation);
        let cohesive = self.cracks.add_forces(&e.position, &mut out.translation);
        self.elastic = stored + hourglass + cohesive;
        self.work = work;
    }

    fn energy(&self) -> LawEnergy {
        LawEnergy { elastic: self.elastic, wall_work: 0.0, fracture: self.cracks.dissipated() }
    }

    /// The small-strain operator applied to v: exact at the reference state (the conservative
    /// form is linear in u there); about a deformed state it leaves out the geometric stiffness.
    fn add_stiffness_product(&self, _model: &Model, v: &Dofs, y: &mut Dofs) {
        let n = self.weight.len();
        let mut scratch = self.product_scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let (work, f) = &mut *scratch;
        work.resize(n, self.params.gradient == Gradient::Cell);
        f.clear();
        f.resize(n, [0.0; 2]);
        let u = |i: usize| v.translation[i];
        self.strain_stage(&u, false, work);
        self.force_stage(&u, work, f);
        for (yi, fi) in y.translation.iter_mut().zip(f.iter()) {
            *yi = sub(*yi, *fi);
        }
    }

    /// ½ max_i A_i l (λ_i+2μ_i) Σ_j |g_ij|²: about half the diagonal stiffness, so it never
    /// shortens the step below what the power iteration gives.
    fn max_pair_stiffness(&self, _model: &Model) -> f64 {
        (0..self.weight.len())
            .map(|i| {
                let g2: f64 = self.stars.slots(i).map(|s| self.stars.g[s][0].powi(2) + self.stars.g[s][1].powi(2)).sum();
                0.5 * self.weight[i] * (self.lambda[i] + 2.0 * self.mu[i]) * g2
            })
            .fold(0.0, f64::max)
    }

    fn lines(&self, out: &mut LineSet) {
        self.cracks.lines(out);
    }

    fn failed_links(&mut self, model: &Model, out: &mut Vec<LinkFailure>) {
        if self.params.breakage == Breakage::None {
            return;
        }
        let softening = matches!(self.params.breakage, Breakage::Softening { .. });
        let (e, stars, state) = (&model.elements, &self.stars, self.state());
        for i in 0..e.len() {
            for s in stars.slots(i) {
                let j = stars.neighbour[s] as usize;
                if j < i {
                    continue;
                }
                let d = sub(e.position[j], e.position[i]);
                let (si, sj) = (self.strength[i], self.strength[j]);
                let tensile = si[0].min(sj[0]);
                // The normal traction on the face when it fails (the strain criterion: f_t).
                let mut normal = tensile;
                let mode = if self.params.criterion == FailureCriterion::Strain {
                    let tensile_strain = (si[0] / self.young[i]).min(sj[0] / self.young[j]);
                    let shear = (si[1] / self.mu[i]).min(sj[1] / self.mu[j]);
                    let reference = stars.d[s];
                    let length = norm(reference);
                    // The mean rotation of the two elements takes the rigid part out of the slip.
                    let [c, sn] = add(state[i].rotation, state[j].rotation);
                    let unrotated = [c * d[0] + sn * d[1], -sn * d[0] + c * d[1]];
                    let back = scale(unrotated, 1.0 / norm([c, sn]));
                    let slip = (reference[0] * back[1] - reference[1] * back[0]) / (length * length);
                    if (norm(d) - length) / length > tensile_strain {
                        Some(FailureMode::Tension)
                    } else if slip.abs() > shear {
                        Some(FailureMode::Shear)
                    } else {
                        None
                    }
                } else {
                    let n = scale(d, 1.0 / norm(d));
                    let (a, b) = (state[i].stress, state[j].stress);
                    let sig = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])];
                    let traction = [sig[0] * n[0] + sig[2] * n[1], sig[2] * n[0] + sig[1] * n[1]];
                    normal = traction[0] * n[0] + traction[1] * n[1];
                    let shear = (traction[1] * n[0] - traction[0] * n[1]).abs();
                    let (cohesion, friction) = (si[1].min(sj[1]), si[2].min(sj[2]));
                    let opens = if self.params.criterion == FailureCriterion::Principal {
                        let (centre, radius) = (0.5 * (sig[0] + sig[1]), (0.25 * (sig[0] - sig[1]).powi(2) + sig[2] * sig[2]).sqrt());
                        // n·σn = centre + radius cos 2θ, θ the angle to σ₁: within 60° when cos 2θ ≥ −½.
                        centre + radius > tensile && normal - centre >= -0.5 * radius
                    } else {
                        normal > tensile
                    };
                    if opens {
                        Some(FailureMode::Tension)
                    } else if shear > cohesion + (-normal).max(0.0) * friction {
                        Some(FailureMode::Shear)
                    } else {
                        None
                    }
                };
                if let Some(mode) = mode {
                    let link = stars.link[s] as usize;
                    out.push(LinkFailure { link, mode });
                    if softening && mode == FailureMode::Tension {
                        self.cracks.open([i as u32, j as u32], normal.min(tensile), tensile, self.faces[link].length * model.depth, norm(d));
                    }
                }
            }
        }
    }

    fn links_changed(&mut self, model: &Model) {
        self.stars = Stars::build(model, &self.params, &self.mu, &self.faces);
    }

    fn element_fields(&self, out: &mut Vec<(String, Vec<f64>)>) {
        let state = self.state();
        let field = |name: &str, f: &dyn Fn(&ElementState) -> f64| (name.to_string(), state.iter().map(f).collect());
        out.push(field("b", &|s| s.b));
        out.push(field("a", &|s| s.a));
        out.push(field("strain_xx", &|s| s.strain[0]));
        out.push(field("strain_zz", &|s| s.strain[1]));
        out.push(field("strain_xz", &|s| s.strain[2]));
        out.push(field("stress_xx", &|s| s.stress[0]));
        out.push(field("stress_zz", &|s| s.stress[1]));
        out.push(field("stress_xz", &|s| s.stress[2]));
        out.push(("continuum".to_string(), self.stars.continuum.iter().map(|&c| c as u8 as f64).collect()));
    }
}

#[cfg(test)]
mod tests;
