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
//!
//! Rotation tie (conservative form): W_r = ½ Σ_i k_r,i (θ_i − φ_i)², k_r,i = 4 μ_c,i A_i l with
//! μ_c = `rotation_tie` · μ, ties each disc's own rotation θ_i to the continuum's rotation φ_i
//! (the polar angle of F_i; ½ rot u in small strain). Without it the disc rotation is a free dof:
//! contact shear on a surface disc spins it, and a body resting on the surface rolls on the discs
//! as on rollers. Its stress −k_r (θ − φ) ∂φ/∂F joins P_i, so the forces stay −∂W/∂u exactly.

mod cohesive;
mod star;

use std::f64::consts::{PI, TAU};

use rayon::prelude::*;

use super::{Breakage, Dofs, Interaction, LawEnergy, LineSet, LinkFailure};
use crate::geom::{add, norm, perp, scale, sub, Vec2};
use crate::model::{FailureMode, Model};
use cohesive::CohesiveCracks;
pub use star::Stars;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceForm {
    /// Pair forces from each element's stress: equal and opposite, energy-consistent.
    Conservative,
    /// The paper's eq. 7: forces from the gradients of b and a.
    Paper,
}

/// The modulus multiplying ∇b in the paper form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperModulus {
    /// λ + 2μ, what the 2-D Navier equation gives.
    PWave,
    /// E, as the paper writes (equal to λ+2μ only for ν = 0).
    Young,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// cohesive crack that dissipates G_f per unit of crack normal to σ₁ (see `cohesive`); shear
    /// failure is brittle.
    pub breakage: Breakage,
    /// G_II (J/m²) with softening breakage: a link failing in shear softens into a cohesive
    /// tangential crack that dissipates G_II per unit face (see `cohesive`); `None`: brittle.
    pub shear_fracture_energy: Option<f64>,
    /// What a link fails on.
    pub criterion: FailureCriterion,
    /// The regions (indices) whose elements form the continuum; `None`: every element. Links to
    /// elements outside are left to other laws (e.g. a frame of pore springs standing on soil).
    pub regions: Option<Vec<u32>>,
    /// μ_c / μ of the rotation tie (conservative form only; 0: disc rotations free).
    pub rotation_tie: f64,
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
            shear_fracture_energy: None,
            criterion: FailureCriterion::Principal,
            regions: None,
            rotation_tie: DEFAULT_ROTATION_TIE,
        }
    }
}

/// The link failure criterion of the elastic-wave law.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FailureCriterion {
    /// The mean stress of the two elements on the link's plane against the weaker material's
    /// tensile strength and Mohr–Coulomb shear strength.
    Stress,
    /// The link's own strain against the weaker material's strength over its modulus: tension
    /// when (|x_j − x_i| − L0)/L0 exceeds f_t/E, shear when the tangential part of the corotated
    /// relative displacement over L0 exceeds c/G.
    Strain,
    /// The mean stress of the two elements, tension on its largest principal stress: a link
    /// fails when σ₁ exceeds the tensile strength, the link is within 60° of σ₁'s direction and
    /// its face is not in compression,
    /// so a crack normal to σ₁ cuts every face it must (on a hexagonal lattice also the faces at
    /// 30° to it); shear as `Stress`.
    Principal,
}

/// Default hourglass coefficient α (see docs/theory.md: lifts the odd–even modes, changes wave
/// speeds at order (kd)²).
pub const DEFAULT_HOURGLASS: f64 = 0.1;

/// Default μ_c / μ of the rotation tie: off, so that a `rot` boundary condition on a continuum
/// element keeps meaning nothing for the continuum; 1 (a rotational frequency √(8 μ_c/ρ)/r, near
/// the lattice's highest) for soil that a structure touches (docs/theory.md).
pub const DEFAULT_ROTATION_TIE: f64 = 0.0;

/// What the paper form reads of every neighbour besides the kinematics.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct Local {
    rotation: [f64; 2],
    b: f64,
    a: f64,
}

/// Strain state of one element (computed on request from the last stage 1).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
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

/// M_i −= k_r,i (θ_i − φ_i): the rotation tie's moment on each disc.
fn add_tie_moments(tie: &[f64], moment: &mut [f64]) {
    for (m, t) in moment.iter_mut().zip(tie) {
        *m -= t;
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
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
    /// Crushing of each element's material (see `material::Crushing`), its crack band √A_i, and
    /// κ_i, the largest compressive strain it has reached; empty when no material crushes.
    crushing: Vec<Option<crate::material::Crushing>>,
    band: Vec<f64>,
    crushed: Vec<f64>,
    /// Energy each element has lost to crushing (J per model depth): the drop of its stored
    /// energy at fixed strain as its damage grew.
    crush_work: Vec<f64>,
    work: Work,
    /// u_i = x_i − X_i of the last force evaluation, and X_i (for the energy).
    displacement: Vec<Vec2>,
    reference: Vec<Vec2>,
    /// The stored energy of the last force evaluation, formed when asked for (see `energy`).
    #[serde(with = "crate::checkpoint::once")]
    elastic: std::sync::OnceLock<f64>,
    /// The recoverable energy of the cohesive cracks at the last force evaluation.
    cohesive: f64,
    /// Element states for the failure check, and σ₁ and the Mohr radius of each (apart: the
    /// link sweep reads them for every pair).
    states: Vec<ElementState>,
    bounds: Vec<[f64; 2]>,
    failing: Vec<bool>,
    /// Buffers of the stiffness product, kept so that stiffness-proportional damping, which needs
    /// the product every step, allocates nothing in the step loop.
    #[serde(skip)]
    product_scratch: std::sync::Mutex<(Work, Vec<Vec2>)>,
}

/// The per-element state of one force evaluation. Every array has one entry per element; each
/// pass writes only what a later pass or the output reads, so the link sweeps stream few bytes.
#[derive(Default, serde::Serialize, serde::Deserialize)]
struct Work {
    /// The gradient H_i the stress comes from (the star gradient, or the cell gradient).
    strain: Vec<[f64; 4]>,
    /// Cell gradient only: the corrected gradient G_i (stage 1a); otherwise G_i = H_i.
    star: Vec<[f64; 4]>,
    /// Cell gradient only: the first Piola stress P_i, read by stages 2a and 2.
    piola: Vec<[f64; 4]>,
    /// M_i of the pair force (M_i + M_j) d_ij (see `force_stage`).
    pair: Vec<[f64; 4]>,
    /// Paper force form only.
    local: Vec<Local>,
    /// k_r,i (θ_i − φ_i), the rotation tie's moment on the disc (with the sign of −M).
    tie: Vec<f64>,
}

impl Work {
    fn resize(&mut self, n: usize) {
        for v in [&mut self.strain, &mut self.star, &mut self.piola, &mut self.pair] {
            v.resize(n, [0.0; 4]);
        }
        self.local.resize(n, Local::default());
        self.tie.resize(n, 0.0);
    }
}

/// A link that fails, and what its cohesive crack starts from.
struct LinkCheck {
    mode: FailureMode,
    /// x_j − x_i.
    d: Vec2,
    tensile: f64,
    /// The face's normal traction (the strain criterion: f_t), and |cos θ| to σ₁.
    normal: f64,
    share: f64,
    /// Cohesion, and the shear traction along perp(n) on element i.
    cohesion: f64,
    shear_traction: f64,
}

/// Centre and radius of the Mohr circle of a stress [xx, zz, xz].
fn mohr_circle(s: [f64; 3]) -> (f64, f64) {
    (0.5 * (s[0] + s[1]), (0.25 * (s[0] - s[1]).powi(2) + s[2] * s[2]).sqrt())
}

/// Whether a pair whose elements have (σ₁, Mohr radius) `a` and `b` is surely below the tensile
/// strength and the cohesion on every face. σ₁ and the Mohr radius are convex in the stress, so
/// those of the pair's mean stress are at most the means of the two elements'; the margin covers
/// the round-off of the exact check, which this only spares.
fn below_strength(a: [f64; 2], b: [f64; 2], tensile: f64, cohesion: f64) -> bool {
    let margin = 1.0 - 1e-12;
    0.5 * (a[0] + b[0]) < margin * tensile && 0.5 * (a[1] + b[1]) < margin * cohesion
}

/// The stress [xx, zz, xz] with its compressive principal stresses scaled by `retained` (1 − d).
fn crushed_stress(sig: [f64; 3], retained: f64) -> [f64; 3] {
    if retained >= 1.0 {
        return sig;
    }
    let (centre, radius) = mohr_circle(sig);
    let keep = |p: f64| if p < 0.0 { retained * p } else { p };
    let (p1, p2) = (keep(centre + radius), keep(centre - radius));
    let (c, r) = (0.5 * (p1 + p2), 0.5 * (p1 - p2));
    if radius == 0.0 {
        return [c, c, 0.0];
    }
    let k = r / radius;
    [c + k * (sig[0] - centre), c + k * (sig[1] - centre), k * sig[2]]
}

/// The polar rotation (cos, sin) of F = I + H and the strain U − I in its frame, [xx, zz, xz].
#[inline(always)]
fn polar(h: [f64; 4]) -> ([f64; 2], [f64; 3]) {
    // tan θ = (F_zx − F_xz) / (F_xx + F_zz) makes Rᵀ F symmetric.
    let (y, x) = (h[2] - h[1], 2.0 + h[0] + h[3]);
    let norm = (x * x + y * y).sqrt();
    let (c, s) = (x / norm, y / norm);
    // U = Rᵀ F − I, symmetric by construction of θ; computed from H to keep small strains exact.
    let uxx = c * h[0] + s * h[2] + (c - 1.0);
    let uzz = -s * h[1] + c * h[3] + (c - 1.0);
    let uxz = 0.5 * ((c * h[1] + s * (1.0 + h[3])) + (-s * (1.0 + h[0]) + c * h[2]));
    ([c, s], [uxx, uzz, uxz])
}

/// ∂φ/∂H of the continuum rotation φ (row-major [xx, xz, zx, zz]): the polar angle
/// atan2(H_zx − H_xz, 2 + H_xx + H_zz), or ½ (H_zx − H_xz) in small strain.
#[inline(always)]
fn rotation_and_derivative(h: [f64; 4], corotational: bool) -> (f64, [f64; 4]) {
    if !corotational {
        return (0.5 * (h[2] - h[1]), [0.0, -0.5, 0.5, 0.0]);
    }
    let (y, x) = (h[2] - h[1], 2.0 + h[0] + h[3]);
    let s = x * x + y * y;
    (y.atan2(x), [-y / s, -x / s, x / s, -y / s])
}

/// The least principal value of a symmetric [xx, zz, xz].
fn least_principal(s: [f64; 3]) -> f64 {
    let (centre, radius) = mohr_circle(s);
    centre - radius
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

/// A B for a symmetric B = [xx, xz, zz].
#[inline]
fn mat_mul_symmetric(a: &[f64; 4], b: &[f64; 3]) -> [f64; 4] {
    [a[0] * b[0] + a[1] * b[1], a[0] * b[1] + a[1] * b[2], a[2] * b[0] + a[3] * b[1], a[2] * b[1] + a[3] * b[2]]
}

#[inline]
fn add4(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

#[inline]
fn scale4(a: [f64; 4], s: f64) -> [f64; 4] {
    a.map(|v| v * s)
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
        work.resize(n);
        let strength = (0..n).map(|i| [mat(i).tensile_strength, mat(i).cohesion, mat(i).friction_coefficient()]).collect();
        let cracks = match params.breakage {
            Breakage::Softening { fracture_energy } => CohesiveCracks::new(fracture_energy, params.shear_fracture_energy),
            _ => CohesiveCracks::default(),
        };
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
            crushing: if (0..n).any(|i| mat(i).crushing.is_some()) { (0..n).map(|i| mat(i).crushing).collect() } else { Vec::new() },
            band: if (0..n).any(|i| mat(i).crushing.is_some()) { e.area.iter().map(|a| a.sqrt()).collect() } else { Vec::new() },
            crushed: vec![0.0; n],
            crush_work: vec![0.0; n],
            work,
            displacement: Vec::new(),
            reference: e.reference.clone(),
            elastic: Default::default(),
            cohesive: 0.0,
            states: Vec::new(),
            bounds: Vec::new(),
            failing: Vec::new(),
            product_scratch: Default::default(),
        }
    }

    /// κ_i ← max(κ_i, −σ₂/E) from the elastic trial stress of the last force evaluation: the
    /// damage reaches the next evaluation (one step behind, as an explicit update).
    fn update_crushing(&mut self) {
        if self.crushing.is_empty() {
            return;
        }
        let corotational = self.params.corotational;
        let (mut crushed, mut lost) = (std::mem::take(&mut self.crushed), std::mem::take(&mut self.crush_work));
        crushed.par_iter_mut().zip(lost.par_iter_mut()).enumerate().for_each(|(i, (kappa, lost))| {
            if self.crushing[i].is_none() || !self.active(i) {
                return;
            }
            let h = self.work.strain[i];
            let eps = if corotational { polar(h).1 } else { [h[0], h[3], 0.5 * (h[1] + h[2])] };
            let (lam, mu, tr) = (self.lambda[i], self.mu[i], eps[0] + eps[1]);
            let sig = [lam * tr + 2.0 * mu * eps[0], lam * tr + 2.0 * mu * eps[1], 2.0 * mu * eps[2]];
            let grown = -least_principal(sig) / self.young[i];
            if grown > *kappa {
                let (law, e, h) = (self.crushing[i].as_ref().expect("checked above"), self.young[i], self.band[i]);
                let stored = |k: f64| {
                    let s = crushed_stress(sig, law.retained(e, h, k));
                    0.5 * self.weight[i] * (s[0] * eps[0] + s[1] * eps[1] + 2.0 * s[2] * eps[2])
                };
                *lost += stored(*kappa) - stored(grown);
                *kappa = grown;
            }
        });
        (self.crushed, self.crush_work) = (crushed, lost);
    }

    /// The largest compressive strain κ_i each element has reached (crushing; zeros without it).
    pub fn crushing_strain(&self) -> &[f64] {
        &self.crushed
    }

    pub fn params(&self) -> &ElasticWaveParams {
        &self.params
    }

    pub fn stars(&self) -> &Stars {
        &self.stars
    }

    /// Strain state of every element at the last force evaluation.
    pub fn state(&self) -> Vec<ElementState> {
        (0..self.weight.len()).map(|i| self.element_state(i, true)).collect()
    }

    /// Hold b, a and the stress of these elements at zero (a boundary element of the paper).
    pub fn hold_strain(&mut self, elements: &[u32]) {
        for &i in elements {
            self.held[i as usize] = true;
        }
    }

    /// Polar rotation, strain, stress and energy of element i with displacement gradient h.
    #[inline(always)]
    fn constitutive(&self, i: usize, h: [f64; 4], corotational: bool, angle: bool) -> ([f64; 4], ElementState) {
        let (rot, eps, a) = if corotational {
            let ([c, s], eps) = polar(h);
            ([c, s], eps, if angle { s.atan2(c) } else { 0.0 })
        } else {
            ([1.0, 0.0], [h[0], h[3], 0.5 * (h[1] + h[2])], 0.5 * (h[2] - h[1]))
        };
        let (lam, mu) = (self.lambda[i], self.mu[i]);
        let tr = eps[0] + eps[1];
        let mut sig = [lam * tr + 2.0 * mu * eps[0], lam * tr + 2.0 * mu * eps[1], 2.0 * mu * eps[2]];
        if let Some(Some(law)) = self.crushing.get(i) {
            sig = crushed_stress(sig, law.retained(self.young[i], self.band[i], self.crushed[i]));
        }
        let [c, s] = rot;
        let piola = [c * sig[0] - s * sig[2], c * sig[2] - s * sig[1], s * sig[0] + c * sig[2], s * sig[2] + c * sig[1]];
        let state = ElementState {
            rotation: rot,
            b: tr,
            a,
            strain: rotate_symmetric(eps, rot),
            stress: rotate_symmetric(sig, rot),
            energy: 0.5 * self.weight[i] * (sig[0] * eps[0] + sig[1] * eps[1] + 2.0 * sig[2] * eps[2]),
        };
        (piola, state)
    }

    fn active(&self, i: usize) -> bool {
        !self.held[i] && self.stars.continuum[i]
    }

    /// Strain state of element i at the last force evaluation (`angle`: with the polar angle as
    /// `a`; the failure check does without it).
    fn element_state(&self, i: usize, angle: bool) -> ElementState {
        if self.active(i) {
            self.constitutive(i, self.work.strain[i], self.params.corotational, angle).1
        } else {
            ElementState { rotation: [1.0, 0.0], ..ElementState::default() }
        }
    }

    /// G_i = Σ_j (u_j − u_i) ⊗ g_ij = [Σ_j φ_ij (u_j − u_i) ⊗ d_ij] B_i, the one-ring gradient of
    /// stage 1 (`x`: reference positions).
    #[inline(always)]
    fn star_gradient(&self, i: usize, u: &impl Fn(usize) -> Vec2, x: &[Vec2]) -> [f64; 4] {
        let sum = if self.stars.scaled { self.star_sum::<true>(i, u, x) } else { self.star_sum::<false>(i, u, x) };
        mat_mul_symmetric(&sum, &self.stars.inverse[i])
    }

    /// Σ_j φ_ij (u_j − u_i) ⊗ d_ij; `SCALED` a constant so that the link loop carries no test.
    #[inline(always)]
    fn star_sum<const SCALED: bool>(&self, i: usize, u: &impl Fn(usize) -> Vec2, x: &[Vec2]) -> [f64; 4] {
        let stars = &self.stars;
        let (ui, xi) = (u(i), x[i]);
        // A loop, not a fold: the fold was left out of line and returned its sum through memory.
        let mut sum = [0.0; 4];
        for &j in &stars.neighbour[stars.slots(i)] {
            let j = j as usize;
            let d = sub(x[j], xi);
            let du = sub(u(j), ui);
            sum = add_outer(sum, if SCALED { scale(du, stars.phi(d)) } else { du }, d);
        }
        sum
    }

    /// H_i = G_i C_i + (1/(A_i l)) Σ_j σ_ij (u_j − u_i + G_j (m_ij − X_j)) ⊗ d_ij, the cell
    /// gradient of element i from the corrected gradients `star`.
    #[inline(always)]
    fn cell_gradient(&self, i: usize, g: &[f64; 4], star: &[[f64; 4]], u: &impl Fn(usize) -> Vec2, x: &[Vec2]) -> [f64; 4] {
        let stars = &self.stars;
        let (ui, xi) = (u(i), x[i]);
        let mut sum = [0.0; 4];
        for (&j, face) in stars.neighbour[stars.slots(i)].iter().zip(&stars.face[stars.slots(i)]) {
            let j = j as usize;
            let d = sub(x[j], xi);
            let v = add(sub(u(j), ui), mat_vec(&star[j], sub(face.r, d)));
            sum = add_outer(sum, scale(v, face.sigma), d);
        }
        add4(mat_mul(g, &stars.c[i], false), scale4(sum, 1.0 / self.weight[i]))
    }

    /// M_i from the stress part `q` of element i's pair forces (A_i l P_i B_i, or T_i B_i): less
    /// k_i G_i, the hourglass part, where φ = 1 lets it fold in (else `force_stage` adds it).
    #[inline(always)]
    fn pair_matrix(&self, i: usize, q: [f64; 4], g: &[f64; 4]) -> [f64; 4] {
        if self.stars.scaled {
            q
        } else {
            let k = self.stars.k_hourglass[i];
            [q[0] - k * g[0], q[1] - k * g[1], q[2] - k * g[2], q[3] - k * g[3]]
        }
    }

    /// Stage 1: ∇u, polar rotation, b, a and stress of every element for displacements `u`
    /// (`x`: reference positions).
    ///
    /// Cell gradient, in two passes: G_i of every element, then
    /// H_i = Σ_j (u_j − u_i + G_j (m_ij − X_j)) ⊗ L_ij n_ij / (2 A_i) + G_i C_i, which is
    /// (1/A_i) ∮ u ⊗ n ds with u on a shared face the mean of both elements' linear
    /// reconstructions at its midpoint, and on the rest of the cell boundary (surface, cracks) the
    /// element's own; C_i makes it exact for linear fields whatever the cell.
    fn strain_stage(&self, u: &(impl Fn(usize) -> Vec2 + Sync), theta: &[f64], x: &[Vec2], corotational: bool, work: &mut Work) {
        let stars = &self.stars;
        let angle = self.params.force == ForceForm::Paper;
        let cell = self.params.gradient == Gradient::Cell;
        // With the cell gradient the conservative M_i needs the neighbours' stress: stage 2a.
        let direct = !cell && self.params.force == ForceForm::Conservative;
        let tie = if self.params.force == ForceForm::Conservative { self.params.rotation_tie } else { 0.0 };
        if cell {
            work.star.par_chunks_mut(CHUNK).enumerate().for_each(|(chunk, out)| {
                for (k, g) in out.iter_mut().enumerate() {
                    let i = chunk * CHUNK + k;
                    *g = if self.active(i) { self.star_gradient(i, u, x) } else { [0.0; 4] };
                }
            });
        }
        // Per-element slices cut to n, so that one test of a neighbour index serves them all.
        let n = self.weight.len();
        let (x, star) = (&x[..n], &work.star[..n]);
        work.strain
            .par_chunks_mut(CHUNK)
            .zip(work.piola.par_chunks_mut(CHUNK))
            .zip(work.pair.par_chunks_mut(CHUNK))
            .zip(work.local.par_chunks_mut(CHUNK))
            .zip(work.tie.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(chunk, ((((strain, piola), pair), local), tie_out))| {
                // The link sweep first, then the pointwise constitutive update: its short loop
                // body lets many elements' square roots and divisions overlap.
                for (k, h_out) in strain.iter_mut().enumerate() {
                    let i = chunk * CHUNK + k;
                    *h_out = match (self.active(i), cell) {
                        (false, _) => [0.0; 4],
                        (true, true) => self.cell_gradient(i, &star[i], star, u, x),
                        (true, false) => self.star_gradient(i, u, x),
                    };
                }
                for (k, ((((h, p_out), m_out), lo), t_out)) in strain.iter().zip(piola.iter_mut()).zip(pair.iter_mut()).zip(local.iter_mut()).zip(tie_out.iter_mut()).enumerate() {
                    let i = chunk * CHUNK + k;
                    *t_out = 0.0;
                    if !self.active(i) {
                        (*p_out, *m_out) = ([0.0; 4], [0.0; 4]);
                        *lo = Local { rotation: [1.0, 0.0], b: 0.0, a: 0.0 };
                        continue;
                    }
                    let g = if cell { &star[i] } else { h };
                    let (mut p, st) = self.constitutive(i, *h, corotational, angle);
                    if tie > 0.0 {
                        // P_i += ∂W_r/∂H_i / (A_i l) = −4 μ_c (θ_i − φ_i) ∂φ/∂H; with large rotations
                        // the difference wrapped to (−π, π], so a fragment that turned over is not
                        // wound back (the small-strain operator stays linear).
                        let (phi, dphi) = rotation_and_derivative(*h, corotational);
                        let gap = if corotational { (theta[i] - phi + PI).rem_euclid(TAU) - PI } else { theta[i] - phi };
                        let k = 4.0 * tie * self.mu[i];
                        p = add4(p, scale4(dphi, -k * gap));
                        *t_out = k * self.weight[i] * gap;
                    }
                    if cell {
                        *p_out = p;
                    }
                    if angle {
                        *lo = Local { rotation: st.rotation, b: st.b, a: st.a };
                    }
                    if direct {
                        *m_out = self.pair_matrix(i, scale4(mat_mul_symmetric(&p, &stars.inverse[i]), self.weight[i]), g);
                    } else if !cell || angle {
                        *m_out = self.pair_matrix(i, [0.0; 4], g);
                    }
                }
            });
    }

    /// Stage 2: add the forces of the strain state to `out`.
    ///
    /// Every pair force is (M_i + M_j) d_ij + (k_i + k_j)(u_j − u_i), with φ_ij on the stress part
    /// of M for the paper gradient, plus the paper form's or the cell gradient's own terms.
    /// Conservative form, star gradient: f_i = Σ_j (A_i l P_i g_ij − A_j l P_j g_ji), so
    /// M_i = A_i l P_i B_i − k_i G_i (hourglass: k_i e_ij + k_j e_ji, e_ij = u_j − u_i − G_i d_ij).
    ///
    /// Conservative form, cell gradient: with Π_i = A_i l P_i,
    /// T_i = ∂W/∂G_i = Π_i C_iᵀ − A_i l Σ_j (P_j L_ij n_ij / (2 A_i)) ⊗ (m_ij − X_i) (stage 2a), and
    /// f_i = Σ_j [½ l L_ij (P_i + P_j) n_ij + T_i g_ij − T_j g_ji]: the mean traction on each face
    /// plus the reaction through the corrected gradients, so M_i = T_i B_i − k_i G_i; stage 2a, which
    /// forms every P_j d_ij, adds the face tractions too. A uniform P on a closed cell with
    /// Σ L (m − X) ⊗ n = A I gives T = 0 and Σ L n = 0: no force.
    fn force_stage(&self, u: &(impl Fn(usize) -> Vec2 + Sync), x: &[Vec2], work: &mut Work, out: &mut [Vec2]) {
        let stars = &self.stars;
        let form = self.params.force;
        let cell = self.params.gradient == Gradient::Cell;
        let traction = cell && form == ForceForm::Conservative;
        let n = self.weight.len();
        let x = &x[..n];
        if traction {
            let (piola, star) = (&work.piola[..n], &work.star[..n]);
            work.pair.par_chunks_mut(CHUNK).zip(out.par_chunks_mut(CHUNK)).enumerate().for_each(|(chunk, (pair, out))| {
                for (k, (m, f)) in pair.iter_mut().zip(out.iter_mut()).enumerate() {
                    let i = chunk * CHUNK + k;
                    let (xi, pi) = (x[i], piola[i]);
                    let mut t = scale4(mat_mul(&pi, &stars.c[i], true), self.weight[i]);
                    // The face tractions σ_ij (P_i + P_j) d_ij, summed here where P_j d_ij is at hand.
                    let (mut faces, mut neighbours) = ([0.0; 2], [0.0; 2]);
                    for (&j, face) in stars.neighbour[stars.slots(i)].iter().zip(&stars.face[stars.slots(i)]) {
                        let j = j as usize;
                        let d = sub(x[j], xi);
                        let pd = scale(mat_vec(&piola[j], d), face.sigma);
                        t = add_outer(t, [-pd[0], -pd[1]], face.r);
                        faces = add(faces, scale(d, face.sigma));
                        neighbours = add(neighbours, pd);
                    }
                    *m = self.pair_matrix(i, mat_mul_symmetric(&t, &stars.inverse[i]), &star[i]);
                    *f = add(*f, add(mat_vec(&pi, faces), neighbours));
                }
            });
        }
        let star = if cell { &work.star[..n] } else { &work.strain[..n] };
        let paper = form == ForceForm::Paper;
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(chunk, out)| {
            let first = chunk * CHUNK;
            match (stars.scaled, paper) {
                (false, false) => self.force_chunk::<false, false>(first, out, u, x, work, star),
                (false, true) => self.force_chunk::<false, true>(first, out, u, x, work, star),
                (true, false) => self.force_chunk::<true, false>(first, out, u, x, work, star),
                (true, true) => self.force_chunk::<true, true>(first, out, u, x, work, star),
            }
        });
    }

    /// Stage 2 on the elements of one chunk from element `first` (`star`: the G_i of the
    /// hourglass); the variant is in constants so that its link loop carries no tests.
    #[inline(always)]
    fn force_chunk<const SCALED: bool, const PAPER: bool>(&self, first: usize, out: &mut [Vec2], u: &impl Fn(usize) -> Vec2, x: &[Vec2], work: &Work, star: &[[f64; 4]]) {
        let stars = &self.stars;
        let n = x.len();
        let (local, pair, k_hourglass) = (&work.local[..n], &work.pair[..n], &stars.k_hourglass[..n]);
        for (k, f) in out.iter_mut().enumerate() {
            let i = first + k;
            let (mi, gi, hi) = (pair[i], star[i], k_hourglass[i]);
            let (wi, ui, xi) = (self.weight[i], u(i), x[i]);
            let mut fi = [0.0; 2];
            for &j in &stars.neighbour[stars.slots(i)] {
                let j = j as usize;
                let (d, du, hj) = (sub(x[j], xi), sub(u(j), ui), k_hourglass[j]);
                let mut m = add4(mi, pair[j]);
                if SCALED {
                    m = add4(scale4(m, stars.phi(d)), add4(scale4(gi, -hi), scale4(star[j], -hj)));
                }
                fi = add(fi, add(mat_vec(&m, d), scale(du, hi + hj)));
                if PAPER {
                    let g = stars.weight(i, d);
                    let (si, sj) = (&local[i], &local[j]);
                    let [c, sn] = si.rotation;
                    let gr = [c * g[0] - sn * g[1], sn * g[0] + c * g[1]];
                    let p = self.paper_modulus[i] * (sj.b - si.b);
                    let q = 2.0 * self.mu[i] * (sj.a - si.a);
                    fi = add(fi, scale(add(scale(gr, p), scale(perp(gr), q)), wi));
                }
            }
            *f = add(*f, fi);
        }
    }

    /// Σ_i A_i l ψ(ε_i) + ½ Σ_i k_i Σ_j |e_ij|² + W_r of the strain state in `work` and the
    /// displacements of the last force evaluation, formed only when asked for: the step loop
    /// spends nothing on it.
    fn stored_energy(&self, work: &Work) -> f64 {
        let n = self.weight.len();
        if self.displacement.len() != n {
            return 0.0;
        }
        let (stars, u, x) = (&self.stars, &self.displacement, &self.reference);
        let star = if self.params.gradient == Gradient::Cell { &work.star } else { &work.strain };
        let element = |i: usize| {
            let elastic = if self.active(i) { self.constitutive(i, work.strain[i], self.params.corotational, false).1.energy } else { 0.0 };
            let nonaffine: f64 = stars.neighbour[stars.slots(i)]
                .iter()
                .map(|&j| {
                    let j = j as usize;
                    let e = sub(sub(u[j], u[i]), mat_vec(&star[i], sub(x[j], x[i])));
                    e[0] * e[0] + e[1] * e[1]
                })
                .sum();
            let k_tie = 4.0 * self.params.rotation_tie * self.mu[i] * self.weight[i];
            let tie = if k_tie > 0.0 { 0.5 * work.tie[i] * work.tie[i] / k_tie } else { 0.0 };
            elastic + 0.5 * stars.k_hourglass[i] * nonaffine + tie
        };
        // Summed chunk by chunk in order: the same for any thread count.
        let parts: Vec<f64> = (0..n.div_ceil(CHUNK)).into_par_iter().map(|c| (c * CHUNK..n.min((c + 1) * CHUNK)).map(element).sum()).collect();
        parts.iter().sum()
    }
    /// The failure check of the link in slot `s` of element i, from the element states `state`
    /// and their (σ₁, Mohr radius) `bounds`.
    fn check_link(&self, model: &Model, state: &[ElementState], bounds: &[[f64; 2]], i: usize, s: usize) -> Option<LinkCheck> {
        let e = &model.elements;
        let j = self.stars.neighbour[s] as usize;
        let d = sub(e.position[j], e.position[i]);
        let (si, sj) = (self.strength[i], self.strength[j]);
        let tensile = si[0].min(sj[0]);
        // The normal traction on the face when it fails (the strain criterion: f_t), and
        // |cos θ| to σ₁, the share of the face a crack normal to σ₁ counts (the strain
        // criterion: 1, the link is its own crack).
        let (mut normal, mut share) = (tensile, 1.0);
        // The shear traction along perp(n) on element i (the strain criterion: c, signed as the slip).
        let (cohesion, mut shear_traction) = (si[1].min(sj[1]), 0.0);
        let mode = if self.params.criterion == FailureCriterion::Strain {
            let tensile_strain = (si[0] / self.young[i]).min(sj[0] / self.young[j]);
            let shear = (si[1] / self.mu[i]).min(sj[1] / self.mu[j]);
            let reference = sub(e.reference[j], e.reference[i]);
            let length = norm(reference);
            // The mean rotation of the two elements takes the rigid part out of the slip.
            let [c, sn] = add(state[i].rotation, state[j].rotation);
            let unrotated = [c * d[0] + sn * d[1], -sn * d[0] + c * d[1]];
            let back = scale(unrotated, 1.0 / norm([c, sn]));
            let slip = (reference[0] * back[1] - reference[1] * back[0]) / (length * length);
            shear_traction = cohesion * slip.signum();
            if (norm(d) - length) / length > tensile_strain {
                Some(FailureMode::Tension)
            } else if slip.abs() > shear {
                Some(FailureMode::Shear)
            } else {
                None
            }
        } else if below_strength(bounds[i], bounds[j], tensile, cohesion) {
            None
        } else {
            let n = scale(d, 1.0 / norm(d));
            let (a, b) = (state[i].stress, state[j].stress);
            let sig = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])];
            let traction = [sig[0] * n[0] + sig[2] * n[1], sig[2] * n[0] + sig[1] * n[1]];
            normal = traction[0] * n[0] + traction[1] * n[1];
            shear_traction = traction[1] * n[0] - traction[0] * n[1];
            let (shear, friction) = (shear_traction.abs(), si[2].min(sj[2]));
            let (centre, radius) = mohr_circle(sig);
            // n·σn = centre + radius cos 2θ, θ the angle to σ₁ (any angle when σ is isotropic).
            let cos_2theta = if radius > 0.0 { ((normal - centre) / radius).clamp(-1.0, 1.0) } else { 1.0 };
            share = (0.5 * (1.0 + cos_2theta)).sqrt();
            let opens = if self.params.criterion == FailureCriterion::Principal {
                // Within 60° of σ₁ when cos 2θ ≥ −½; a face pressed together does not open in tension.
                centre + radius > tensile && normal > 0.0 && normal - centre >= -0.5 * radius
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
        mode.map(|mode| LinkCheck { mode, d, tensile, normal, share, cohesion, shear_traction })
    }
}

impl Interaction for ElasticWave {
    fn saved(&self) -> crate::laws::SavedLawRef<'_> {
        crate::laws::SavedLawRef::ElasticWave(self)
    }

    fn name(&self) -> &'static str {
        "elastic_wave"
    }

    fn add_forces(&mut self, model: &Model, _dt: f64, out: &mut Dofs) {
        let e = &model.elements;
        // The displacements once, so that the link sweeps read one array per neighbour, not two.
        let mut displacement = std::mem::take(&mut self.displacement);
        displacement.resize(e.len(), [0.0; 2]);
        displacement.par_chunks_mut(CHUNK).zip(e.position.par_chunks(CHUNK).zip(e.reference.par_chunks(CHUNK))).for_each(|(u, (p, x))| {
            for (u, (p, x)) in u.iter_mut().zip(p.iter().zip(x)) {
                *u = sub(*p, *x);
            }
        });
        let u = |i: usize| displacement[i];
        let mut work = std::mem::take(&mut self.work);
        self.strain_stage(&u, &e.rotation, &e.reference, self.params.corotational, &mut work);
        self.force_stage(&u, &e.reference, &mut work, &mut out.translation);
        add_tie_moments(&work.tie, &mut out.rotation);
        self.cohesive = self.cracks.add_forces(&e.position, &mut out.translation);
        self.elastic = Default::default();
        self.work = work;
        self.update_crushing();
        self.displacement = displacement;
    }

    fn energy(&self) -> LawEnergy {
        let elastic = *self.elastic.get_or_init(|| self.stored_energy(&self.work)) + self.cohesive;
        LawEnergy { elastic, wall_work: 0.0, fracture: self.cracks.dissipated(), plastic: self.crush_work.iter().sum() }
    }

    /// The small-strain operator applied to v: exact at the reference state (the conservative
    /// form is linear in u there); about a deformed state it leaves out the geometric stiffness.
    fn add_stiffness_product(&self, model: &Model, v: &Dofs, y: &mut Dofs) {
        let n = self.weight.len();
        let mut scratch = self.product_scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let (work, f) = &mut *scratch;
        work.resize(n);
        f.clear();
        f.resize(n, [0.0; 2]);
        let (u, x) = (|i: usize| v.translation[i], &model.elements.reference);
        self.strain_stage(&u, &v.rotation, x, false, work);
        self.force_stage(&u, x, work, f);
        for (yi, fi) in y.translation.iter_mut().zip(f.iter()) {
            *yi = sub(*yi, *fi);
        }
        for (yi, t) in y.rotation.iter_mut().zip(&work.tie) {
            *yi += t;
        }
    }

    /// ½ max_i A_i l (λ_i+2μ_i) Σ_j |g_ij|²: about half the diagonal stiffness, so it never
    /// shortens the step below what the power iteration gives.
    fn max_pair_stiffness(&self, model: &Model) -> f64 {
        let x = &model.elements.reference;
        (0..self.weight.len())
            .map(|i| {
                let g = |s: usize| self.stars.weight(i, sub(x[self.stars.neighbour[s] as usize], x[i]));
                let g2: f64 = self.stars.slots(i).map(|s| g(s)[0].powi(2) + g(s)[1].powi(2)).sum();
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
        // Kept buffers, so that the check allocates nothing in the step loop: the element states,
        // the largest principal stress and Mohr radius of each, and whether any of an element's
        // links (to higher-numbered neighbours) fails.
        let (mut state, mut bounds, mut failing) = (std::mem::take(&mut self.states), std::mem::take(&mut self.bounds), std::mem::take(&mut self.failing));
        let n = self.weight.len();
        state.resize(n, ElementState::default());
        bounds.resize(n, [0.0; 2]);
        failing.resize(n, false);
        state.par_iter_mut().zip(bounds.par_iter_mut()).enumerate().for_each(|(i, (s, bound))| {
            *s = self.element_state(i, false);
            let (centre, radius) = mohr_circle(s.stress);
            *bound = [centre + radius, radius];
        });
        let stars = &self.stars;
        let links_of = |i: usize| stars.slots(i).filter(move |&s| stars.neighbour[s] as usize > i);
        failing.par_iter_mut().enumerate().for_each(|(i, f)| *f = links_of(i).any(|s| self.check_link(model, &state, &bounds, i, s).is_some()));
        // The few elements with failing links, in order: the same failures for any thread count.
        for i in (0..n).filter(|&i| failing[i]) {
            for s in links_of(i) {
                let Some(f) = self.check_link(model, &state, &bounds, i, s) else { continue };
                let link = self.stars.link[s] as usize;
                out.push(LinkFailure { link, mode: f.mode });
                let (pair, face) = ([i as u32, self.stars.neighbour[s]], self.faces.get(link).map_or(0.0, |f| f.length * model.depth));
                if softening && f.mode == FailureMode::Tension {
                    self.cracks.open(pair, f.normal.min(f.tensile), f.share, face, norm(f.d));
                } else if softening {
                    self.cracks.slip(pair, f.shear_traction, f.cohesion, face, f.d);
                }
            }
        }
        (self.states, self.bounds, self.failing) = (state, bounds, failing);
    }

    fn links_changed(&mut self, model: &Model) {
        // The energy belongs to the stars the forces came from.
        self.elastic.get_or_init(|| self.stored_energy(&self.work));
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
        if !self.crushing.is_empty() {
            out.push(("crushing_strain".to_string(), self.crushed.clone()));
        }
    }
}

#[cfg(test)]
mod tests;
