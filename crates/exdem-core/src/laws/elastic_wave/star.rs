//! The star of each element: its intact links to other continuum elements, in CSR form, with the
//! per-link gradient weights g_ij (∇u_i = Σ_j (u_j − u_i) ⊗ g_ij) and hourglass stiffnesses.

use crate::geom::{norm, sub, Vec2};
use crate::model::{LinkState, Model};

use crate::power::Face;
use super::{ElasticWaveParams, Gradient};

/// det K / (½ tr K)² below which a star counts as collinear (K is singular or nearly so).
const COLLINEAR: f64 = 1e-6;

/// One element's star, slot by slot; slots of element i are `offset[i]..offset[i+1]`.
#[derive(Clone, Debug, Default)]
pub struct Stars {
    pub offset: Vec<u32>,
    pub neighbour: Vec<u32>,
    /// Slot of the same link in the neighbour's star.
    pub reverse: Vec<u32>,
    /// Index of the slot's link in `model.links`.
    pub link: Vec<u32>,
    /// Reference link vector d_ij = X_j − X_i.
    pub d: Vec<Vec2>,
    /// Gradient weight g_ij: K_i⁻¹ d_ij (corrected) or c_i d_ij / ρ_ij² (paper).
    pub g: Vec<Vec2>,
    /// g_ji of the same link seen from the neighbour (a copy, so that stage 2 reads in order).
    pub g_reverse: Vec<Vec2>,
    /// Cell gradient only (else empty): the face vector L_ij n_ij / (2 A_i), and the face midpoint
    /// m_ij relative to X_i (`r`) and to X_j (`rho`).
    pub w: Vec<Vec2>,
    pub r: Vec<Vec2>,
    pub rho: Vec<Vec2>,
    /// Cell gradient only: C_i = I − Σ_j (m_ij − X_i) ⊗ L_ij n_ij / (2 A_i), [xx, xz, zx, zz].
    pub c: Vec<[f64; 4]>,
    /// Hourglass stiffness of each element's links (N/m per model depth), one value per star so
    /// that the penalty force is the exact energy gradient (see `fill_weights`).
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
        loop {
            let mut changed = false;
            for i in 0..n {
                if !continuum[i] {
                    continue;
                }
                let k = second_moment(slots(i).filter(|&s| live(s, &continuum)).map(|s| sub(e.reference[links.neighbour[s] as usize], e.reference[i])));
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
        let mut stars = Stars { offset: vec![0; n + 1], k_hourglass: vec![0.0; n], continuum, ..Default::default() };
        if cell {
            stars.c = vec![[1.0, 0.0, 0.0, 1.0]; n];
        }
        let mut link_slot = vec![[u32::MAX; 2]; links.len()];
        for i in 0..n {
            if stars.continuum[i] {
                let first = stars.neighbour.len();
                for s in slots(i).filter(|&s| live(s, &stars.continuum)) {
                    let j = links.neighbour[s] as usize;
                    let l = links.link[s] as usize;
                    link_slot[l][(links.pairs[l][0] as usize != i) as usize] = stars.neighbour.len() as u32;
                    stars.neighbour.push(j as u32);
                    stars.link.push(l as u32);
                    let d = sub(e.reference[j], e.reference[i]);
                    stars.d.push(d);
                    if cell {
                        let (face, inv) = (faces[l], 0.5 / e.area[i]);
                        let ln = face.length * inv / norm(d);
                        let (w, r) = ([ln * d[0], ln * d[1]], sub(face.midpoint, e.reference[i]));
                        let c = &mut stars.c[i];
                        *c = [c[0] - r[0] * w[0], c[1] - r[0] * w[1], c[2] - r[1] * w[0], c[3] - r[1] * w[1]];
                        stars.w.push(w);
                        stars.r.push(r);
                        stars.rho.push(sub(face.midpoint, e.reference[j]));
                    }
                }
                stars.k_hourglass[i] = stars.fill_weights(first, params, e.area[i], mu[i] * model.depth);
            }
            stars.offset[i + 1] = stars.neighbour.len() as u32;
        }
        stars.reverse = vec![0; stars.neighbour.len()];
        for [a, b] in link_slot.into_iter().filter(|p| p[0] != u32::MAX) {
            stars.reverse[a as usize] = b;
            stars.reverse[b as usize] = a;
        }
        stars.g_reverse = stars.reverse.iter().map(|&r| stars.g[r as usize]).collect();
        stars
    }

    /// Gradient weights of the star whose slots start at `first`; returns its hourglass stiffness.
    /// W_hg,i = α μ_i A_i l Σ_j |e_ij|² / tr K_i (a mean squared non-affine strain). With one
    /// stiffness per star, Σ_j e_ij ⊗ d_ij = 0 (the normal equations of the corrected gradient),
    /// so k e_ij is exactly ∂W_hg/∂u_j although e_ij depends on u through ∇u_i.
    fn fill_weights(&mut self, first: usize, params: &ElasticWaveParams, area: f64, mu_depth: f64) -> f64 {
        let ds = &self.d[first..];
        let m = ds.len() as f64;
        let k = second_moment(ds.iter().copied());
        let det = k[0] * k[2] - k[1] * k[1];
        let inv = [k[2] / det, -k[1] / det, k[0] / det];
        // Isotropic normalisation: Σ_j n ⊗ n = (m/2) I on a star of m evenly spread links.
        let c = if params.normalise { 2.0 / m } else { 1.0 };
        for &d in ds {
            let rho2 = d[0] * d[0] + d[1] * d[1];
            self.g.push(match params.gradient {
                Gradient::Corrected | Gradient::Cell => [inv[0] * d[0] + inv[1] * d[1], inv[1] * d[0] + inv[2] * d[1]],
                Gradient::Paper => [c * d[0] / rho2, c * d[1] / rho2],
            });
        }
        2.0 * params.hourglass * mu_depth * area / (k[0] + k[2])
    }

    pub fn slots(&self, i: usize) -> std::ops::Range<usize> {
        self.offset[i] as usize..self.offset[i + 1] as usize
    }
}
