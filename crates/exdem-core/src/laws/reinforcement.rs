//! Reinforcement links: steel bars between consecutive elements along a member's faces, in
//! parallel with the concrete pore springs (the way the Applied Element Method models
//! reinforcement). Each bar is an axial, elastic–plastic spring with linear kinematic hardening,
//! the same in tension and compression:
//!
//!   ε = (|x_j − x_i| − L0)/L0,  σ = E_s (ε − ε_p),  |σ − α| ≤ f_y,  α = H ε_p,
//!   H = E_s E_t/(E_s − E_t), E_t = hardening · E_s (the slope after yield).
//!
//! A bar ruptures when its strain reaches the rupture strain in tension, and carries no force
//! after. So a reinforced member cracks in the concrete (pore springs break), yields in the steel,
//! and separates only when its bars rupture.

use super::{Dofs, Interaction, LawEnergy, LineSet};
use crate::geom::{add, dot, norm, perp, scale, sub, Vec2};
use crate::model::Model;

/// Steel of the bars.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BarSteel {
    /// E_s (Pa).
    pub youngs_modulus: f64,
    /// f_y (Pa).
    pub yield_stress: f64,
    /// E_t / E_s after yield, 0 ≤ hardening < 1.
    pub hardening: f64,
    /// Tensile strain at rupture.
    pub rupture_strain: f64,
}

impl BarSteel {
    /// Check every rule; the message starts with the key it concerns.
    pub fn validate(&self) -> Result<(), String> {
        for (key, v) in [("E", self.youngs_modulus), ("yield_stress", self.yield_stress), ("rupture_strain", self.rupture_strain)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{key} = {v}: must be a finite number > 0"));
            }
        }
        if !(0.0..1.0).contains(&self.hardening) {
            return Err(format!("hardening = {}: the ratio E_t/E_s must be in [0, 1)", self.hardening));
        }
        if self.rupture_strain <= self.yield_stress / self.youngs_modulus {
            return Err(format!("rupture_strain = {}: must exceed the yield strain f_y/E_s = {:.3e}", self.rupture_strain, self.yield_stress / self.youngs_modulus));
        }
        Ok(())
    }

    fn kinematic_modulus(&self) -> f64 {
        let et = self.hardening * self.youngs_modulus;
        self.youngs_modulus * et / (self.youngs_modulus - et)
    }
}

/// One bar's state: plastic strain, whether it is yielding now, whether it ruptured.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct BarState {
    pub(crate) plastic: f64,
    pub(crate) yielding: bool,
    pub(crate) ruptured: bool,
    /// Axial force (tension positive), current length and direction, for output and stiffness.
    pub(crate) force: f64,
    pub(crate) rho: f64,
    pub(crate) normal: Vec2,
    /// ∫ σ dε_p so far (Pa): the plastic work per unit volume.
    pub(crate) plastic_work: f64,
}

/// Stress update of one bar at total strain `strain` (return mapping); returns σ.
pub(crate) fn steel_stress(steel: &BarSteel, s: &mut BarState, strain: f64) -> f64 {
    if s.ruptured || strain >= steel.rupture_strain {
        s.ruptured = true;
        s.yielding = false;
        return 0.0;
    }
    let e = steel.youngs_modulus;
    let h = steel.kinematic_modulus();
    let trial = e * (strain - s.plastic);
    let excess = (trial - h * s.plastic).abs() - steel.yield_stress;
    s.yielding = excess > 0.0;
    if !s.yielding {
        return trial;
    }
    let dp = excess / (e + h) * (trial - h * s.plastic).signum();
    s.plastic += dp;
    s.plastic_work += (trial - e * dp) * dp;
    trial - e * dp
}

/// Bars as output lines: kind 2, compression positive, state 1 once yielded and 2 ruptured.
pub(crate) fn bar_lines(pairs: &[[u32; 2]], states: &[BarState], out: &mut LineSet) {
    for (p, s) in pairs.iter().zip(states) {
        out.lines.push(*p);
        out.kind.push(2);
        out.normal_force.push(-s.force);
        out.state.push(if s.ruptured { 2 } else if s.plastic != 0.0 { 1 } else { 0 });
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
pub struct Reinforcement {
    steel: BarSteel,
    pairs: Vec<[u32; 2]>,
    /// Bar area in the model depth (m²) and reference length (m) of each bar.
    area: Vec<f64>,
    length: Vec<f64>,
    state: Vec<BarState>,
    elastic: f64,
}

impl Reinforcement {
    pub fn new(model: &Model, steel: BarSteel, bars: Vec<([u32; 2], f64)>) -> Reinforcement {
        let e = &model.elements;
        let length = bars.iter().map(|(p, _)| norm(sub(e.reference[p[1] as usize], e.reference[p[0] as usize]))).collect();
        let n = bars.len();
        Reinforcement {
            steel,
            pairs: bars.iter().map(|b| b.0).collect(),
            area: bars.iter().map(|b| b.1).collect(),
            length,
            state: vec![BarState::default(); n],
            elastic: 0.0,
        }
    }

    /// Bars that ruptured so far.
    pub fn ruptured(&self) -> usize {
        self.state.iter().filter(|s| s.ruptured).count()
    }

    /// Bars yielding at the last evaluation.
    pub fn yielding(&self) -> usize {
        self.state.iter().filter(|s| s.yielding).count()
    }

    /// Axial force of each bar (tension positive) at the last evaluation.
    pub fn forces(&self) -> Vec<f64> {
        self.state.iter().map(|s| s.force).collect()
    }
}

impl Interaction for Reinforcement {
    fn saved(&self) -> super::SavedLawRef<'_> {
        super::SavedLawRef::Reinforcement(self)
    }

    fn name(&self) -> &'static str {
        "reinforcement"
    }

    fn add_forces(&mut self, model: &Model, _dt: f64, out: &mut Dofs) {
        let e = &model.elements;
        let mut elastic = 0.0;
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let d = sub(e.position[j], e.position[i]);
            let rho = norm(d);
            let s = &mut self.state[k];
            let sigma = steel_stress(&self.steel, s, rho / self.length[k] - 1.0);
            s.force = sigma * self.area[k];
            s.rho = rho;
            s.normal = scale(d, 1.0 / rho);
            // Recoverable energy: the elastic part of the strain.
            elastic += 0.5 * sigma * sigma / self.steel.youngs_modulus * self.area[k] * self.length[k];
            let f = scale(s.normal, s.force);
            out.translation[i] = add(out.translation[i], f);
            out.translation[j] = sub(out.translation[j], f);
        }
        self.elastic = elastic;
    }

    fn energy(&self) -> LawEnergy {
        LawEnergy { elastic: self.elastic, ..Default::default() }
    }

    fn add_stiffness_product(&self, _model: &Model, v: &Dofs, y: &mut Dofs) {
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let s = &self.state[k];
            if s.ruptured || s.rho == 0.0 {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            let tangent = if s.yielding { self.steel.hardening * self.steel.youngs_modulus } else { self.steel.youngs_modulus };
            let g = sub(v.translation[j], v.translation[i]);
            let t = perp(s.normal);
            let yd = add(scale(s.normal, tangent * self.area[k] / self.length[k] * dot(g, s.normal)), scale(t, s.force / s.rho * dot(g, t)));
            y.translation[j] = add(y.translation[j], yd);
            y.translation[i] = sub(y.translation[i], yd);
        }
    }

    fn max_pair_stiffness(&self, _model: &Model) -> f64 {
        self.area.iter().zip(&self.length).map(|(a, l)| self.steel.youngs_modulus * a / l).fold(0.0, f64::max)
    }

    fn lines(&self, out: &mut LineSet) {
        bar_lines(&self.pairs, &self.state, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn steel() -> BarSteel {
        BarSteel { youngs_modulus: 2e11, yield_stress: 4e8, hardening: 0.01, rupture_strain: 0.05 }
    }

    #[test]
    fn a_strain_cycle_follows_the_bilinear_kinematic_law_and_ruptures_once() {
        let st = steel();
        let mut s = BarState::default();
        let ey = 2e-3;
        // Elastic.
        assert!((steel_stress(&st, &mut s, 1e-3) - 2e8).abs() < 1e-3 && !s.yielding);
        // Hardening branch: σ = f_y + E_t (ε − ε_y).
        let sigma = steel_stress(&st, &mut s, 0.01);
        assert!((sigma - (4e8 + 0.01 * 2e11 * (0.01 - ey))).abs() < 1.0, "{sigma}");
        // Unloading is elastic with E_s.
        let back = steel_stress(&st, &mut s, 0.009);
        assert!((sigma - back - 2e11 * 1e-3).abs() < 1.0 && !s.yielding);
        // Reverse yield after a stress range of 2 f_y (kinematic hardening, Bauschinger effect):
        // at ε = 0.01 − 2 f_y/E_s = 0.006.
        let (mut before, mut after) = (s, s);
        steel_stress(&st, &mut before, 0.0061);
        steel_stress(&st, &mut after, 0.0059);
        assert!(!before.yielding && after.yielding);
        steel_stress(&st, &mut s, 0.0);
        // Compression yields like tension.
        let mut c = BarState::default();
        assert!((steel_stress(&st, &mut c, -0.01) + 4e8 + 0.01 * 2e11 * (0.01 - ey)).abs() < 1.0);
        // Rupture at the rupture strain, and never carries force again.
        assert_eq!(steel_stress(&st, &mut s, 0.05), 0.0);
        assert!(s.ruptured);
        assert_eq!(steel_stress(&st, &mut s, 0.0), 0.0);
    }

    #[test]
    fn bad_steel_names_the_key() {
        let mut st = steel();
        st.rupture_strain = 1e-3;
        assert!(st.validate().unwrap_err().starts_with("rupture_strain"));
        st = steel();
        st.hardening = 1.0;
        assert!(st.validate().unwrap_err().starts_with("hardening"));
        assert!(steel().validate().is_ok());
    }
}
