//! The star of each element: its intact links to other continuum elements, in CSR form, with the
//! per-element gradient matrix B_i (∇u_i = Σ_j (u_j − u_i) ⊗ g_ij, g_ij = φ_ij B_i d_ij) and
//! hourglass stiffnesses. Link vectors d_ij = X_j − X_i are read from the reference positions, so
//! a slot stores little beyond its neighbour: the link sweeps stream few bytes.

use crate::geom::{norm, sub, Vec2};
use crate::model::{LinkState, Model};

use crate::power::Face;
use super::{ElasticWaveParams, Gradient};

/// det K / (½ tr K)² below which a star counts as collinear (K is singular or nearly so).
const COLLINEAR: f64 = 1e-6;

/// What the cell gradient reads of one link slot.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct SlotFace {
    /// The face midpoint m_ij relative to X_i.
    pub r: Vec2,
    /// l L_ij / (2 |d_ij|): the face vector times A_i l is σ_ij d_ij, the same from both sides.
    pub sigma: f64,
}

/// One element's star, slot by slot; slots of element i are `offset[i]..offset[i+1]`.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Stars {
    pub offset: Vec<u32>,
    pub neighbour: Vec<u32>,
    /// Index of the slot's link in `model.links`.
    pub link: Vec<u32>,
    /// Gradient matrix B_i as [xx, xz, zz]: K_i⁻¹ (corrected, cell) or c_i I (paper).
    pub inverse: Vec<[f64; 3]>,
    /// Whether g_ij carries φ_ij = 1/|d_ij|² (the paper gradient); else φ_ij = 1.
    pub scaled: bool,
    /// Cell gradient only (else empty): one face per slot.
    pub face: Vec<SlotFace>,
    /// Cell gradient only: C_i = I − Σ_j (m_ij − X_i) ⊗ L_ij n_ij / (2 A_i), [xx, xz, zx, zz].
    pub c: Vec<[f64; 4]>,
    /// Hourglass stiffness of each element's links (N/m per model depth), one value per star so
    /// that the penalty force is the exact energy gradient (see `build`).
    pub k_hourglass: Vec<f64>,
    /// Whether each element belongs to the continuum (else it is a pure DEM element).
    pub continuum: Vec<bool>,
}

/// K = Σ d ⊗ d as [xx, xz, zz].
fn second_moment(ds: impl Iterator<Item = Vec2>) -> [f64; 3] {
    ds.fold([0.0; 3], |k, d| [k[0] + d[0] * d[0], k[1] + d[0] * d[1], k[2] + d[1] * d[1]])
}

fn collinear(k: [f64; 3]) -> bool {
    let det = k[0] * k[2] - k[1] * k[1];
    let half_trace = 0.5 * (k[0] + k[2]);
    !(det > COLLINEAR * half_trace * half_trace)
}

impl Stars {
    /// Stars from the model's intact links. An element whose intact links to continuum elements
    /// do not span the plane leaves the continuum; that can strip a neighbour of its last
    /// non-collinear pair, so the exclusion is repeated until nothing changes.
    /// `faces` (one per link) are read by the cell gradient only.
    pub fn build(model: &Model, params: &ElasticWaveParams, mu: &[f64], faces: &[Face]) -> Stars {
        let e = &model.elements;
        let links = &model.links;
        let n = e.len();
        let cell = params.gradient == Gradient::Cell;
        let mut continuum: Vec<bool> = (0..n).map(|i| params.regions.as_ref().is_none_or(|r| r.contains(&e.region[i])) && (!cell || e.area[i] > 0.0)).collect();
        let live = |s: usize, continuum: &[bool]| links.state[links.link[s] as usize] != LinkState::Broken && continuum[links.neighbour[s] as usize];
        let slots = |i: usize| links.offset.get(i).map_or(0, |&o| o as usize)..links.offset.get(i + 1).map_or(0, |&o| o as usize);
        let link_vector = |i: usize, s: usize| sub(e.reference[links.neighbour[s] as usize], e.reference[i]);
        loop {
            let mut changed = false;
            for i in 0..n {
                if !continuum[i] {
                    continue;
                }
                let k = second_moment(slots(i).filter(|&s| live(s, &continuum)).map(|s| link_vector(i, s)));
                // The literal sum of eq. 6 is defined on any non-empty star.
                let degenerate = if params.normalise || params.gradient != Gradient::Paper { collinear(k) } else { k[0] + k[2] == 0.0 };
                if degenerate {
                    continuum[i] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let scaled = params.gradient == Gradient::Paper;
        let mut stars = Stars { offset: vec![0; n + 1], inverse: vec![[0.0; 3]; n], scaled, k_hourglass: vec![0.0; n], continuum, ..Default::default() };
        if cell {
            stars.c = vec![[1.0, 0.0, 0.0, 1.0]; n];
        }
        for i in 0..n {
            if stars.continuum[i] {
                let first = stars.neighbour.len();
                for s in slots(i).filter(|&s| live(s, &stars.continuum)) {
                    let l = links.link[s] as usize;
                    stars.neighbour.push(links.neighbour[s]);
                    stars.link.push(l as u32);
                    if cell {
                        let d = link_vector(i, s);
                        let (face, inv) = (faces[l], 0.5 / e.area[i]);
                        let ln = face.length * inv / norm(d);
                        let (w, r) = ([ln * d[0], ln * d[1]], sub(face.midpoint, e.reference[i]));
                        let c = &mut stars.c[i];
                        *c = [c[0] - r[0] * w[0], c[1] - r[0] * w[1], c[2] - r[1] * w[0], c[3] - r[1] * w[1]];
                        stars.face.push(SlotFace { r, sigma: 0.5 * model.depth * face.length / norm(d) });
                    }
                }
                let k = second_moment((first..stars.neighbour.len()).map(|s| sub(e.reference[stars.neighbour[s] as usize], e.reference[i])));
                let m = (stars.neighbour.len() - first) as f64;
                stars.inverse[i] = gradient_matrix(k, m, params);
                // W_hg,i = α μ_i A_i l Σ_j |e_ij|² / tr K_i (a mean squared non-affine strain). With one
                // stiffness per star, Σ_j e_ij ⊗ d_ij = 0 (the normal equations of the corrected
                // gradient), so k e_ij is exactly ∂W_hg/∂u_j although e_ij depends on u through ∇u_i.
                stars.k_hourglass[i] = 2.0 * params.hourglass * (mu[i] * model.depth) * e.area[i] / (k[0] + k[2]);
            }
            stars.offset[i + 1] = stars.neighbour.len() as u32;
        }
        stars
    }

    pub fn slots(&self, i: usize) -> std::ops::Range<usize> {
        self.offset[i] as usize..self.offset[i + 1] as usize
    }

    /// The gradient weight g_ij = φ_ij B_i d_ij.
    #[inline(always)]
    pub fn weight(&self, i: usize, d: Vec2) -> Vec2 {
        let b = &self.inverse[i];
        let phi = self.phi(d);
        [phi * (b[0] * d[0] + b[1] * d[1]), phi * (b[1] * d[0] + b[2] * d[1])]
    }

    /// φ_ij: 1/|d_ij|² for the paper gradient, else 1.
    #[inline(always)]
    pub fn phi(&self, d: Vec2) -> f64 {
        if self.scaled {
            1.0 / (d[0] * d[0] + d[1] * d[1])
        } else {
            1.0
        }
    }
}

/// B_i for a star of m links with second moment K.
fn gradient_matrix(k: [f64; 3], m: f64, params: &ElasticWaveParams) -> [f64; 3] {
    match params.gradient {
        Gradient::Corrected | Gradient::Cell => {
            let det = k[0] * k[2] - k[1] * k[1];
            [k[2] / det, -k[1] / det, k[0] / det]
        }
        Gradient::Paper => {
            // Isotropic normalisation: Σ_j n ⊗ n = (m/2) I on a star of m evenly spread links.
            let c = if params.normalise { 2.0 / m } else { 1.0 };
            [c, 0.0, c]
        }
    }
}
