//! Embedded reinforcement (DESIGN §3.4a): steel bars with their own nodes, placed along polylines
//! inside the concrete and tied to it by a bond–slip law, so that a bar is developed over its
//! anchorage length rather than through one link.
//!
//! * Bar nodes are elements of radius zero (they take no contact and no links). Consecutive nodes
//!   are joined by steel segments, elastic–plastic with kinematic hardening
//!   (`reinforcement::BarSteel`); a bar ruptures where the mean strain over a gauge length
//!   reaches the rupture strain, so the drift at rupture does not depend on the segment length.
//! * Each node sits in a triangle of three linked concrete elements; the concrete point under the
//!   node moves with them, x_c = Σ N_a x_a (barycentric weights fixed at set-up, exact for any
//!   rigid motion). The slip s = (x_node − x_c)·t along the bar's tangent t — the reference
//!   tangent turned by the host triangle's rotation, so that it does not depend on the bar's own
//!   nodes (a tangent from the bar's chord made the bond a follower force, which fluttered
//!   under strong shaking) — carries the bond stress τ(s) over the node's share of the bar
//!   surface, P_k = (4 A_s / d_b) L_k; across
//!   the bar an elastic spring of the bond's initial stiffness keeps the bar in its channel. The
//!   reactions go to the three elements with the weights N_a, so forces balance and the pair is
//!   conservative while the bond is elastic.
//! * Bond envelope (fib Model Code 2010, §6.1.1, pull-out, good bond conditions by default):
//!   τ = τ_max (s/s1)^α up to s1, τ_max to s2, linear down to τ_f at s3, τ_f beyond; below
//!   s0 = s1/50 the ascending branch is replaced by its secant (the power law's infinite initial
//!   stiffness would stop the explicit step). Unloading is elastic with that secant stiffness;
//!   the strength in either direction is the envelope at the largest slip reached, so after the
//!   peak a reversed load finds only the degraded (in the end frictional) bond.

use super::reinforcement::{bar_lines, steel_stress, BarState, BarSteel};
use super::{Dofs, Interaction, LawEnergy, LineSet};
use crate::geom::{add, dot, norm, perp, scale, sub, Vec2};
use crate::model::Model;

/// The bond–slip envelope τ(s) of fib Model Code 2010 (slips in m, stresses in Pa).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondLaw {
    pub tau_max: f64,
    pub s1: f64,
    pub s2: f64,
    pub s3: f64,
    pub alpha: f64,
    pub tau_f: f64,
}

impl BondLaw {
    /// Pull-out failure, good bond (MC2010 Table 6.1-1): τ_max = 2.5 √f_c (MPa), s1 = 1 mm,
    /// s2 = 2 mm, s3 = the clear rib spacing (here 10 mm, that of a 25 mm bar), α = 0.4,
    /// τ_f = 0.4 τ_max.
    pub fn model_code_2010(compressive_strength: f64) -> BondLaw {
        let tau_max = 2.5e6 * (compressive_strength / 1e6).sqrt();
        BondLaw { tau_max, s1: 1e-3, s2: 2e-3, s3: 10e-3, alpha: 0.4, tau_f: 0.4 * tau_max }
    }

    /// Check every rule; the message starts with the key it concerns.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.tau_max.is_finite() && self.tau_max > 0.0) {
            return Err(format!("tau_max = {}: must be a finite number > 0 (Pa)", self.tau_max));
        }
        if !(self.s1 > 0.0 && self.s2 >= self.s1 && self.s3 > self.s2 && self.s3.is_finite()) {
            return Err(format!("s1 = {}, s2 = {}, s3 = {}: need 0 < s1 ≤ s2 < s3 (m)", self.s1, self.s2, self.s3));
        }
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(format!("alpha = {}: the exponent of the ascending branch must be in (0, 1]", self.alpha));
        }
        if !(self.tau_f >= 0.0 && self.tau_f <= self.tau_max) {
            return Err(format!("tau_f = {}: the frictional bond must be in [0, tau_max]", self.tau_f));
        }
        Ok(())
    }

    fn s0(&self) -> f64 {
        self.s1 / 50.0
    }

    /// The envelope at slip magnitude s ≥ 0.
    pub fn envelope(&self, s: f64) -> f64 {
        let s0 = self.s0();
        if s < s0 {
            s * self.initial_stiffness()
        } else if s <= self.s1 {
            self.tau_max * (s / self.s1).powf(self.alpha)
        } else if s <= self.s2 {
            self.tau_max
        } else if s <= self.s3 {
            self.tau_max - (self.tau_max - self.tau_f) * (s - self.s2) / (self.s3 - self.s2)
        } else {
            self.tau_f
        }
    }

    /// The secant stiffness τ(s0)/s0 (Pa/m): loading below s0, and every unloading.
    pub fn initial_stiffness(&self) -> f64 {
        self.tau_max * (self.s0() / self.s1).powf(self.alpha) / self.s0()
    }
}

/// Bond state of one node: plastic slip, the largest slip magnitude reached, the last stress.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct BondState {
    plastic: f64,
    /// ∫ τ ds_p so far (J/m²).
    plastic_work: f64,
    peak: f64,
    tau: f64,
    slip: f64,
}

/// The bond stress at slip `slip` (return mapping onto the envelope at the largest slip).
fn bond_stress(law: &BondLaw, k0: f64, st: &mut BondState, slip: f64) -> f64 {
    let trial = k0 * (slip - st.plastic);
    st.peak = st.peak.max(slip.abs());
    let bound = law.envelope(st.peak);
    let tau = if trial.abs() > bound {
        let tau = bound * trial.signum();
        let plastic = slip - tau / k0;
        st.plastic_work += tau * (plastic - st.plastic);
        st.plastic = plastic;
        tau
    } else {
        trial
    };
    st.tau = tau;
    st.slip = slip;
    tau
}

/// One bar as placed: its node elements in order along it, its area in the model depth (m²),
/// its diameter, and the host triangle and weights of each node.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    pub nodes: Vec<u32>,
    pub area: f64,
    pub diameter: f64,
    pub hosts: Vec<([u32; 3], [f64; 3])>,
}

/// The triangle of linked elements (among `candidates`, by their flags) that holds p best: the
/// one whose least barycentric weight is largest, around the nearest candidate. `None` when p
/// lies outside by more than one triangle (least weight below −1): a bar may run between the
/// outer element centres and the face, not beyond.
pub fn host_triangle(model: &Model, candidate: &[bool], p: Vec2) -> Option<([u32; 3], [f64; 3])> {
    let x = &model.elements.reference;
    let distance = |i: usize| norm(sub(x[i], p));
    let nearest = (0..candidate.len()).filter(|&i| candidate[i]).min_by(|&a, &b| distance(a).total_cmp(&distance(b)))?;
    let ring: Vec<usize> = model.links.neighbours(nearest).iter().map(|&j| j as usize).filter(|&j| candidate[j]).collect();
    let weights = |a: usize, b: usize, c: usize| -> Option<[f64; 3]> {
        let (e1, e2, q) = (sub(x[b], x[a]), sub(x[c], x[a]), sub(p, x[a]));
        let det = e1[0] * e2[1] - e1[1] * e2[0];
        if det.abs() < 1e-12 * dot(e1, e1).max(dot(e2, e2)) {
            return None;
        }
        let wb = (q[0] * e2[1] - q[1] * e2[0]) / det;
        let wc = (e1[0] * q[1] - e1[1] * q[0]) / det;
        Some([1.0 - wb - wc, wb, wc])
    };
    let mut best: Option<([u32; 3], [f64; 3])> = None;
    for (k, &j) in ring.iter().enumerate() {
        for &l in &ring[k + 1..] {
            if !model.links.neighbours(j).contains(&(l as u32)) {
                continue;
            }
            if let Some(w) = weights(nearest, j, l) {
                let least = w.iter().cloned().fold(f64::INFINITY, f64::min);
                if best.is_none_or(|(_, bw)| least > bw.iter().cloned().fold(f64::INFINITY, f64::min)) {
                    best = Some(([nearest as u32, j as u32, l as u32], w));
                }
            }
        }
    }
    best.filter(|(_, w)| w.iter().all(|&v| v >= -1.0))
}

#[derive(serde::Serialize, serde::Deserialize)]
pub struct EmbeddedBars {
    steel: BarSteel,
    bond: BondLaw,
    k0: f64,
    /// Segments: node elements, area, reference length, steel state, and the first and one past
    /// the last segment of the gauge window centred on each.
    segment: Vec<[u32; 2]>,
    segment_area: Vec<f64>,
    length: Vec<f64>,
    steel_state: Vec<BarState>,
    window: Vec<[u32; 2]>,
    strain: Vec<f64>,
    /// Nodes: element, reference tangent, the inverse of the host triangle's reference edges
    /// [X_b − X_a, X_c − X_a] (row-major), host triangle and weights, bond surface P_k (m²),
    /// bond state.
    node: Vec<u32>,
    tangent0: Vec<Vec2>,
    edges_inverse: Vec<[f64; 4]>,
    host: Vec<[u32; 3]>,
    weight: Vec<[f64; 3]>,
    surface: Vec<f64>,
    bond_state: Vec<BondState>,
    elastic: f64,
}

impl EmbeddedBars {
    /// The law over placed bars; `gauge_length` (m) is the base of the rupture strain.
    pub fn new(model: &Model, steel: BarSteel, bond: BondLaw, gauge_length: f64, bars: &[Bar]) -> EmbeddedBars {
        let x = &model.elements.reference;
        let mut law = EmbeddedBars {
            steel,
            bond,
            k0: bond.initial_stiffness(),
            segment: Vec::new(),
            segment_area: Vec::new(),
            length: Vec::new(),
            steel_state: Vec::new(),
            window: Vec::new(),
            strain: Vec::new(),
            node: Vec::new(),
            tangent0: Vec::new(),
            edges_inverse: Vec::new(),
            host: Vec::new(),
            weight: Vec::new(),
            surface: Vec::new(),
            bond_state: Vec::new(),
            elastic: 0.0,
        };
        for bar in bars {
            let first = law.segment.len();
            let n = bar.nodes.len();
            let at = |k: usize| x[bar.nodes[k] as usize];
            let lengths: Vec<f64> = (0..n - 1).map(|k| norm(sub(at(k + 1), at(k)))).collect();
            // Arc length of each segment's midpoint, for the gauge windows.
            let mut arc = Vec::with_capacity(n - 1);
            let mut run = 0.0;
            for &l in &lengths {
                arc.push(run + 0.5 * l);
                run += l;
            }
            for k in 0..n - 1 {
                law.segment.push([bar.nodes[k], bar.nodes[k + 1]]);
                law.segment_area.push(bar.area);
                law.length.push(lengths[k]);
                let lo = arc.iter().position(|&a| a >= arc[k] - 0.5 * gauge_length).unwrap_or(k);
                let hi = arc.iter().rposition(|&a| a <= arc[k] + 0.5 * gauge_length).unwrap_or(k);
                law.window.push([(first + lo) as u32, (first + hi + 1) as u32]);
            }
            let perimeter = 4.0 * bar.area / bar.diameter;
            for k in 0..n {
                let share = 0.5 * (if k > 0 { lengths[k - 1] } else { 0.0 } + if k + 1 < n { lengths[k] } else { 0.0 });
                law.node.push(bar.nodes[k]);
                let chord = sub(at((k + 1).min(n - 1)), at(k.saturating_sub(1)));
                law.tangent0.push(scale(chord, 1.0 / norm(chord)));
                let h = bar.hosts[k].0.map(|e| x[e as usize]);
                let (e1, e2) = (sub(h[1], h[0]), sub(h[2], h[0]));
                let det = e1[0] * e2[1] - e2[0] * e1[1];
                law.edges_inverse.push([e2[1] / det, -e2[0] / det, -e1[1] / det, e1[0] / det]);
                law.host.push(bar.hosts[k].0);
                law.weight.push(bar.hosts[k].1);
                law.surface.push(perimeter * share);
            }
        }
        law.steel_state = vec![BarState::default(); law.segment.len()];
        law.strain = vec![0.0; law.segment.len()];
        law.bond_state = vec![BondState::default(); law.node.len()];
        law
    }

    /// Axial force of each segment (tension positive, N) at the last evaluation.
    pub fn segment_forces(&self) -> Vec<f64> {
        self.steel_state.iter().map(|s| s.force).collect()
    }

    /// The node elements of each segment.
    pub fn segments(&self) -> &[[u32; 2]] {
        &self.segment
    }

    /// Strain of each segment at the last evaluation.
    pub fn segment_strains(&self) -> &[f64] {
        &self.strain
    }

    /// The element of each bar node, in the order of `node_bond`.
    pub fn nodes(&self) -> &[u32] {
        &self.node
    }

    /// Slip (m) and bond stress (Pa) of each node at the last evaluation.
    pub fn node_bond(&self) -> Vec<[f64; 2]> {
        self.bond_state.iter().map(|b| [b.slip, b.tau]).collect()
    }

    /// Segments that have yielded at some time (plastic strain ≠ 0), and that ruptured.
    pub fn yielded(&self) -> usize {
        self.steel_state.iter().filter(|s| s.plastic != 0.0).count()
    }

    pub fn ruptured(&self) -> usize {
        self.steel_state.iter().filter(|s| s.ruptured).count()
    }

    /// The reference tangent of node k turned by the rotation of its host triangle (the polar
    /// rotation of F = [x_b − x_a, x_c − x_a] [X_b − X_a, X_c − X_a]⁻¹).
    fn tangent(&self, model: &Model, k: usize) -> Vec2 {
        let p = &model.elements.position;
        let h = self.host[k].map(|e| p[e as usize]);
        let (e1, e2, inv) = (sub(h[1], h[0]), sub(h[2], h[0]), &self.edges_inverse[k]);
        // F = E inv with E = [e1 e2] (columns).
        let f = [e1[0] * inv[0] + e2[0] * inv[2], e1[0] * inv[1] + e2[0] * inv[3], e1[1] * inv[0] + e2[1] * inv[2], e1[1] * inv[1] + e2[1] * inv[3]];
        let (c, s) = (f[0] + f[3], f[2] - f[1]);
        let r = (c * c + s * s).sqrt();
        let t = self.tangent0[k];
        if r == 0.0 {
            return t;
        }
        let (c, s) = (c / r, s / r);
        [c * t[0] - s * t[1], s * t[0] + c * t[1]]
    }

    /// Rupture where the gauge-length mean strain reaches the rupture strain: the most strained
    /// segment of that window lets go.
    fn check_rupture(&mut self) {
        // A window's mean reaches the rupture strain only if one of its segments does.
        if !self.strain.iter().any(|&s| s >= self.steel.rupture_strain) {
            return;
        }
        for k in 0..self.segment.len() {
            let [lo, hi] = self.window[k];
            let (lo, hi) = (lo as usize, hi as usize);
            if self.steel_state[lo..hi].iter().any(|s| s.ruptured) {
                continue;
            }
            let (mut stretch, mut base) = (0.0, 0.0);
            for m in lo..hi {
                stretch += self.strain[m] * self.length[m];
                base += self.length[m];
            }
            if stretch / base >= self.steel.rupture_strain {
                let worst = (lo..hi).max_by(|&a, &b| self.strain[a].total_cmp(&self.strain[b])).unwrap_or(k);
                self.steel_state[worst].ruptured = true;
                self.steel_state[worst].force = 0.0;
            }
        }
    }
}

impl Interaction for EmbeddedBars {
    fn saved(&self) -> super::SavedLawRef<'_> {
        super::SavedLawRef::EmbeddedBars(self)
    }

    fn name(&self) -> &'static str {
        "embedded_bars"
    }

    fn add_forces(&mut self, model: &Model, _dt: f64, out: &mut Dofs) {
        let p = &model.elements.position;
        // The rupture is decided over the gauge length below, not per segment.
        let steel = BarSteel { rupture_strain: f64::INFINITY, ..self.steel };
        let mut elastic = 0.0;
        for k in 0..self.segment.len() {
            let [i, j] = self.segment[k].map(|v| v as usize);
            let d = sub(p[j], p[i]);
            let rho = norm(d);
            self.strain[k] = rho / self.length[k] - 1.0;
            let s = &mut self.steel_state[k];
            if s.ruptured {
                continue;
            }
            let sigma = steel_stress(&steel, s, self.strain[k]);
            s.force = sigma * self.segment_area[k];
            s.rho = rho;
            s.normal = scale(d, 1.0 / rho);
            elastic += 0.5 * sigma * sigma / self.steel.youngs_modulus * self.segment_area[k] * self.length[k];
            let f = scale(s.normal, s.force);
            out.translation[i] = add(out.translation[i], f);
            out.translation[j] = sub(out.translation[j], f);
        }
        self.check_rupture();
        for k in 0..self.node.len() {
            let t = self.tangent(model, k);
            let (h, w) = (self.host[k], self.weight[k]);
            let under = (0..3).fold([0.0; 2], |acc, a| add(acc, scale(p[h[a] as usize], w[a])));
            let delta = sub(p[self.node[k] as usize], under);
            let tau = bond_stress(&self.bond, self.k0, &mut self.bond_state[k], dot(delta, t));
            let across = dot(delta, perp(t));
            let stiffness = self.k0 * self.surface[k];
            let f = add(scale(t, tau * self.surface[k]), scale(perp(t), stiffness * across));
            elastic += 0.5 * (tau * tau / self.k0 * self.surface[k] + stiffness * across * across);
            let i = self.node[k] as usize;
            out.translation[i] = sub(out.translation[i], f);
            for a in 0..3 {
                let e = h[a] as usize;
                out.translation[e] = add(out.translation[e], scale(f, w[a]));
            }
        }
        self.elastic = elastic;
    }

    fn energy(&self) -> LawEnergy {
        let steel: f64 = self.steel_state.iter().zip(&self.segment_area).zip(&self.length).map(|((s, a), l)| s.plastic_work * a * l).sum();
        let bond: f64 = self.bond_state.iter().zip(&self.surface).map(|(b, p)| b.plastic_work * p).sum();
        LawEnergy { elastic: self.elastic, plastic: steel + bond, ..Default::default() }
    }

    fn add_stiffness_product(&self, model: &Model, v: &Dofs, y: &mut Dofs) {
        for (k, &[i, j]) in self.segment.iter().enumerate() {
            let s = &self.steel_state[k];
            let (i, j) = (i as usize, j as usize);
            let normal = if s.rho > 0.0 { s.normal } else { scale(sub(model.elements.position[j], model.elements.position[i]), 1.0 / self.length[k]) };
            if s.ruptured {
                continue;
            }
            let g = sub(v.translation[j], v.translation[i]);
            let axial = self.steel.youngs_modulus * self.segment_area[k] / self.length[k];
            let geometric = if s.rho > 0.0 { s.force / s.rho } else { 0.0 };
            let yd = add(scale(normal, axial * dot(g, normal)), scale(perp(normal), geometric * dot(g, perp(normal))));
            y.translation[j] = add(y.translation[j], yd);
            y.translation[i] = sub(y.translation[i], yd);
        }
        for k in 0..self.node.len() {
            let (h, w) = (self.host[k], self.weight[k]);
            let under = (0..3).fold([0.0; 2], |acc, a| add(acc, scale(v.translation[h[a] as usize], w[a])));
            let rel = sub(v.translation[self.node[k] as usize], under);
            // The elastic bond stiffness along and across: an upper bound of the tangent.
            let g = scale(rel, self.k0 * self.surface[k]);
            let i = self.node[k] as usize;
            y.translation[i] = add(y.translation[i], g);
            for a in 0..3 {
                let e = h[a] as usize;
                y.translation[e] = sub(y.translation[e], scale(g, w[a]));
            }
        }
    }

    fn max_pair_stiffness(&self, _model: &Model) -> f64 {
        let steel = self.segment_area.iter().zip(&self.length).map(|(a, l)| self.steel.youngs_modulus * a / l);
        let bond = self.surface.iter().map(|s| self.k0 * s);
        steel.chain(bond).fold(0.0, f64::max)
    }

    /// Each segment with its lighter node, each bond with its node: the bar nodes' own bound.
    fn pair_frequency_squared(&self, model: &Model) -> f64 {
        let m = &model.elements.mass;
        let steel = self.segment.iter().enumerate().map(|(k, &[i, j])| 2.0 * self.steel.youngs_modulus * self.segment_area[k] / self.length[k] / m[i as usize].min(m[j as usize]));
        let bond = self.node.iter().zip(&self.surface).map(|(&i, s)| 2.0 * self.k0 * s / m[i as usize]);
        steel.chain(bond).fold(0.0, f64::max)
    }

    fn embedded_bars(&self) -> Option<&EmbeddedBars> {
        Some(self)
    }

    fn lines(&self, out: &mut LineSet) {
        bar_lines(&self.segment, &self.steel_state, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bond_envelope_follows_model_code_2010() {
        let law = BondLaw::model_code_2010(30e6);
        assert!((law.tau_max - 2.5e6 * 30f64.sqrt()).abs() < 1e-6);
        assert!((law.envelope(0.5e-3) - law.tau_max * 0.5f64.powf(0.4)).abs() < 1e-6);
        assert_eq!(law.envelope(1.5e-3), law.tau_max);
        assert!((law.envelope(6e-3) - (law.tau_max - 0.6 * law.tau_max * 0.5)).abs() < 1e-6);
        assert_eq!(law.envelope(0.02), law.tau_f);
        // Continuous where the secant start joins the power law.
        let s0 = law.s1 / 50.0;
        assert!((law.envelope(s0 * (1.0 - 1e-12)) - law.envelope(s0)).abs() < 1e-3 * law.envelope(s0));
        assert!(law.validate().is_ok());
        assert!(BondLaw { s3: 1e-3, ..law }.validate().unwrap_err().starts_with("s1"));
        assert!(BondLaw { tau_f: 2.0 * law.tau_max, ..law }.validate().unwrap_err().starts_with("tau_f"));
    }

    #[test]
    fn bond_unloads_elastically_and_reverses_on_the_degraded_envelope() {
        let law = BondLaw::model_code_2010(30e6);
        let k0 = law.initial_stiffness();
        let mut st = BondState::default();
        // Loading to 5 mm (softening branch): on the envelope.
        let tau = bond_stress(&law, k0, &mut st, 5e-3);
        assert!((tau - law.envelope(5e-3)).abs() < 1e-6);
        // Unloading by 0.01 mm: elastic with k0.
        let back = bond_stress(&law, k0, &mut st, 5e-3 - 1e-5);
        assert!((tau - back - k0 * 1e-5).abs() < 1e-6 * tau);
        // Reversed to −1 mm: bounded by the envelope at the largest slip, 5 mm, not τ_max.
        let reverse = bond_stress(&law, k0, &mut st, -1e-3);
        assert!((reverse + law.envelope(5e-3)).abs() < 1e-6, "{reverse}");
    }
}
