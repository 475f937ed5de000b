//! Tension softening of the elastic-wave law: a link that fails in tension leaves the continuum
//! at once (its face becomes a crack face of the cell gradient) and a cohesive crack takes over
//! the face's normal traction, softening linearly with the opening.
//!
//! At the break the continuum stops carrying the face's traction, so a uniform stress across it
//! is balanced by the cohesive force F_0 = σ_n L_ij l, σ_n the normal traction of the face when it
//! failed (an extrinsic cohesive law): the stored energy is continuous and no energy appears at
//! the break. The opening δ = |x_j − x_i| − ρ_0 is measured from the distance at the break; on the
//! envelope F = F_0 (1 − δ/δ_c). The face is a piece of a crack normal to σ₁ whose share of the
//! crack is its projection L_ij |cos θ| (θ between the link and σ₁), so δ_c = 2 G_f |cos θ| / σ_n
//! makes ½ F_0 δ_c = G_f L_ij |cos θ| l: a crack that separates fully has dissipated G_f per unit
//! of its length normal to σ₁, whatever the element size and the lattice (docs/theory.md).
//! Unloading and reloading follow the secant to the origin (F = F(δ_max) δ/δ_max, recoverable
//! energy ½ F δ); a closed crack (δ ≤ 0) carries nothing, contact does. The force is bounded by
//! F_0, so the steep secant after a tiny opening cannot make the explicit step unstable; it is
//! left out of the critical-step estimate.
//!
//! Shear softening (with a mode-II fracture energy G_II): a link that fails in shear gets a
//! cohesive tangential force instead, along the face's tangent t at the break, starting at the
//! face's shear traction (its cohesive part, at most c) F_0 = min(|τ|, c) L_ij l and softening
//! with the slip s = t·(x_j − x_i) − s_0 since the break to zero at s_c = 2 G_II L_ij l / F_0
//! (2 G_II / c for a face that failed at τ = c), secant back through the origin in either
//! direction, so it dissipates G_II L_ij l. Normal compression and friction are the element
//! springs' (contact). The tangent is fixed at the break: the slip is a small-rotation measure.

use crate::geom::{add, dot, norm, perp, scale, sub, Vec2};
use crate::model::LinkState;

use super::super::LineSet;

/// What a crack softens with.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
enum Measure {
    /// Tension: the opening |x_j − x_i| − ρ_0, the force along the line of centres; nothing
    /// while closed.
    Opening { rest: f64 },
    /// Shear: the slip t·(x_j − x_i) − s_0 along the face's tangent at the break, t oriented so
    /// that the face resisted a positive slip; the force along t, either way, until the faces
    /// have also moved apart by s_c (from ρ_0, the length at the break).
    Slip { tangent: Vec2, origin: f64, rest: f64 },
}

/// The cohesive cracks of one law, one entry per failed link that still carries traction.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CohesiveCracks {
    fracture_energy: f64,
    /// G_II (J/m²); `None`: shear failures stay brittle.
    shear_fracture_energy: Option<f64>,
    pairs: Vec<[u32; 2]>,
    /// F_0 (N) and the opening or slip δ_c (m) at which the force has softened to zero.
    capacity: Vec<f64>,
    critical: Vec<f64>,
    measure: Vec<Measure>,
    /// Largest |opening| or |slip| so far (softening history) and the force of the last evaluation.
    opening_max: Vec<f64>,
    force: Vec<f64>,
    /// ½ F_0 δ_c of the cracks that separated fully (J).
    separated: f64,
}

impl CohesiveCracks {
    pub fn new(fracture_energy: f64, shear_fracture_energy: Option<f64>) -> CohesiveCracks {
        CohesiveCracks { fracture_energy, shear_fracture_energy, ..Default::default() }
    }

    fn push(&mut self, pair: [u32; 2], capacity: f64, critical: f64, measure: Measure) {
        self.pairs.push(pair);
        self.capacity.push(capacity);
        self.critical.push(critical);
        self.measure.push(measure);
        self.opening_max.push(0.0);
        self.force.push(0.0);
    }

    /// A link of face length × depth `face` between elements `pair` failed in tension at distance
    /// `rest`, its face carrying the normal traction `traction` > 0; `share` = |cos θ|, the
    /// fraction of the face that the crack normal to σ₁ counts (1: the face is its own crack).
    pub fn open(&mut self, pair: [u32; 2], traction: f64, share: f64, face: f64, rest: f64) {
        self.push(pair, traction * face, 2.0 * self.fracture_energy * share / traction, Measure::Opening { rest });
    }

    /// A link failed in shear at relative position `d` = x_j − x_i, its face carrying the shear
    /// traction `shear` along perp(d/|d|) (on element i, from j), `cohesion` the weaker c. Returns
    /// false when shear failures are brittle (no G_II) or the face carried no shear.
    pub fn slip(&mut self, pair: [u32; 2], shear: f64, cohesion: f64, face: f64, d: Vec2) -> bool {
        let (Some(g), traction) = (self.shear_fracture_energy, shear.abs().min(cohesion)) else {
            return false;
        };
        if !(traction > 0.0) {
            return false;
        }
        let tangent = scale(perp(d), shear.signum() / norm(d));
        self.push(pair, traction * face, 2.0 * g / traction, Measure::Slip { tangent, origin: dot(tangent, d), rest: norm(d) });
        true
    }

    /// Add the cohesive forces at `position` to `out` and advance the softening history;
    /// cracks that have opened or slipped past δ_c are dropped. Returns the recoverable energy
    /// Σ ½ F δ.
    pub fn add_forces(&mut self, position: &[Vec2], out: &mut [Vec2]) -> f64 {
        let mut stored = 0.0;
        let mut k = 0;
        while k < self.pairs.len() {
            let [i, j] = self.pairs[k].map(|v| v as usize);
            let d = sub(position[j], position[i]);
            // The measure along `direction`, the unit vector the force on i acts along.
            let (opening, direction, closes, apart) = match self.measure[k] {
                Measure::Opening { rest } => {
                    let length = norm(d);
                    (length - rest, scale(d, 1.0 / length), true, false)
                }
                Measure::Slip { tangent, origin, rest } => (dot(tangent, d) - origin, tangent, false, norm(d) - rest >= self.critical[k]),
            };
            let (cap, critical) = (self.capacity[k], self.critical[k]);
            if opening.abs() >= critical {
                // The area under the envelope: ½ F_0 δ_c.
                self.separated += 0.5 * cap * critical;
                self.remove(k);
                continue;
            }
            let max = self.opening_max[k].max(opening.abs());
            self.opening_max[k] = max;
            let envelope = cap * (1.0 - max / critical);
            let f = if closes && opening <= 0.0 {
                0.0
            } else if opening.abs() >= max {
                // At the break (max = 0) the force is F_0 in the direction the face carried it.
                if opening < 0.0 { -envelope } else { envelope }
            } else {
                envelope * opening / max
            };
            if apart {
                // A shear crack whose faces have parted lets go: its energy so far, dissipated
                // and stored, is spent.
                self.separated += 0.5 * cap * max + 0.5 * f * opening;
                self.remove(k);
                continue;
            }
            self.force[k] = f;
            stored += 0.5 * f * opening;
            let pull = scale(direction, f);
            out[i] = add(out[i], pull);
            out[j] = sub(out[j], pull);
            k += 1;
        }
        stored
    }

    fn remove(&mut self, k: usize) {
        self.pairs.swap_remove(k);
        self.capacity.swap_remove(k);
        self.critical.swap_remove(k);
        self.measure.swap_remove(k);
        self.opening_max.swap_remove(k);
        self.force.swap_remove(k);
    }

    /// Energy the cracks have dissipated so far: the area under the envelope up to δ_max less the
    /// secant triangle that unloading would give back, ½ F_0 δ_max per open crack.
    pub fn dissipated(&self) -> f64 {
        self.separated + self.capacity.iter().zip(&self.opening_max).map(|(cap, max)| 0.5 * cap * max).sum::<f64>()
    }

    /// ½ F_0 δ_c of each open crack: what it will have dissipated when it separates.
    #[cfg(test)]
    pub fn at_separation(&self) -> Vec<f64> {
        self.capacity.iter().zip(&self.critical).map(|(cap, critical)| 0.5 * cap * critical).collect()
    }

    /// The cracks as damaged lines, tension negative as for links.
    pub fn lines(&self, out: &mut LineSet) {
        for ((pair, f), measure) in self.pairs.iter().zip(&self.force).zip(&self.measure) {
            out.lines.push(*pair);
            out.kind.push(0);
            out.normal_force.push(if let Measure::Opening { .. } = measure { -f } else { 0.0 });
            out.state.push(LinkState::Damaged as i32);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two elements pulled apart, pushed back and pulled to separation: the work of the cohesive
    /// force is G_f L l, the unloading follows the secant, and a closed crack carries nothing.
    #[test]
    fn a_crack_dissipates_the_fracture_energy_over_its_face() {
        let (gf, ft, face) = (100.0, 1e5, 0.02);
        let mut c = CohesiveCracks::new(gf, None);
        c.open([0, 1], ft, 1.0, face, 1.0);
        let critical = 2.0 * gf / ft;
        let mut work = 0.0;
        let mut last = (0.0, 0.0);
        // Opening history: to 0.3 δ_c, back to −0.1 δ_c, then out past δ_c.
        let mut path: Vec<f64> = (0..=300).map(|k| 0.3 * critical * k as f64 / 300.0).collect();
        path.extend((0..=400).map(|k| 0.3 * critical - 0.4 * critical * k as f64 / 400.0));
        path.extend((0..=1200).map(|k| -0.1 * critical + 1.2 * critical * k as f64 / 1200.0));
        for &delta in &path {
            let mut f = vec![[0.0; 2]; 2];
            let position = [[0.0, 0.0], [1.0 + delta, 0.0]];
            c.add_forces(&position, &mut f);
            // The force pulls the elements together: −f on element 1 opens it.
            let force = -f[1][0];
            assert!((f[0][0] + f[1][0]).abs() < 1e-12, "equal and opposite");
            if delta > 0.0 && delta < 0.3 * critical && c.pairs.len() == 1 && c.opening_max[0] > delta + 1e-15 {
                let expect = ft * face * (1.0 - 0.3) * delta / (0.3 * critical);
                assert!((force - expect).abs() < 1e-9 * ft * face, "secant: {force} vs {expect}");
            }
            if delta <= 0.0 {
                assert_eq!(force, 0.0, "a closed crack carries nothing");
            }
            work += 0.5 * (force + last.1) * (delta - last.0);
            last = (delta, force);
        }
        assert_eq!(c.pairs.len(), 0, "the crack separated");
        assert!((work - gf * face).abs() < 2e-3 * gf * face, "work {work} vs G_f L l = {}", gf * face);
        assert!((c.dissipated() - gf * face).abs() < 1e-12 * gf * face);
    }

    /// A face at 60° to σ₁ = f_t on a crack normal to σ₁ opened by w along σ₁: it carries
    /// σ_n = f_t cos²θ, opens by w cos θ along its link, and has dissipated G_f L cos θ l (its share
    /// of the crack) when it lets go, at w = 2 G_f / (f_t cos²θ).
    #[test]
    fn an_inclined_face_dissipates_the_fracture_energy_of_its_projection() {
        let (gf, ft, face, theta) = (100.0, 1e5, 0.02, std::f64::consts::PI / 3.0);
        let (cos, sin) = (theta.cos(), theta.sin());
        let mut c = CohesiveCracks::new(gf, None);
        c.open([0, 1], ft * cos * cos, cos, face, 10.0);
        let separation = 2.0 * gf / (ft * cos * cos);
        let (mut work, mut last, mut apart) = (0.0, (0.0, 0.0), f64::NAN);
        for k in 0..=20000 {
            let w = 1.5 * separation * k as f64 / 20000.0;
            let mut f = vec![[0.0; 2]; 2];
            c.add_forces(&[[0.0, 0.0], [10.0 * cos + w, 10.0 * sin]], &mut f);
            // The force along the crack normal that holds the crack shut.
            let force = -f[1][0];
            work += 0.5 * (force + last.1) * (w - last.0);
            last = (w, force);
            if c.pairs.is_empty() && apart.is_nan() {
                apart = w;
            }
        }
        let share = gf * face * cos;
        assert!((work - share).abs() < 1e-3 * share, "work {work} vs G_f L cos θ l = {share}");
        assert!((c.dissipated() - share).abs() < 1e-12 * share);
        // |x_j − x_i| − ρ_0 = w cos θ + w² sin²θ / (2 ρ_0) + …: 0.06 % more at the separation.
        assert!((apart / separation - 1.0).abs() < 2e-3, "separated at w = {apart}, closed form {separation}");
    }

    /// A face that failed in shear at τ = c, slipped forwards, back past the break by more than
    /// forwards, then forwards to separation: the secant passes through the origin both ways,
    /// reversing the force, and the work of the cohesive force is G_II L l.
    #[test]
    fn a_shear_crack_dissipates_the_mode_two_energy_over_its_face() {
        let (g2, c, face) = (200.0, 5e4, 0.02);
        let mut cracks = CohesiveCracks::new(100.0, Some(g2));
        assert!(cracks.slip([0, 1], -c, c, face, [1.0, 0.0]), "a crack with G_II");
        let critical = 2.0 * g2 / c;
        // The face held element 0 along −z: slips count along −z.
        let mut path: Vec<f64> = (0..=300).map(|k| 0.3 * critical * k as f64 / 300.0).collect();
        path.extend((0..=800).map(|k| 0.3 * critical - 0.8 * critical * k as f64 / 800.0));
        path.extend((0..=1700).map(|k| -0.5 * critical + 1.7 * critical * k as f64 / 1700.0));
        let (mut work, mut last) = (0.0, (0.0, 0.0));
        for &s in &path {
            let mut f = vec![[0.0; 2]; 2];
            cracks.add_forces(&[[0.0, 0.0], [1.0, -s]], &mut f);
            assert!(f[0][0].abs() < 1e-12 && (f[0][1] + f[1][1]).abs() < 1e-12, "tangential, equal and opposite");
            // The force on element 1 against its slip.
            let force = f[1][1];
            if cracks.pairs.len() == 1 && s.abs() < cracks.opening_max[0] - 1e-15 {
                let secant = c * face * (1.0 - cracks.opening_max[0] / critical) * s / cracks.opening_max[0];
                assert!((force - secant).abs() < 1e-9 * c * face, "secant at s = {s}: {force} vs {secant}");
            }
            work += 0.5 * (force + last.1) * (s - last.0);
            last = (s, force);
        }
        assert_eq!(cracks.pairs.len(), 0, "the crack separated");
        assert!((work - g2 * face).abs() < 2e-3 * g2 * face, "work {work} vs G_II L l = {}", g2 * face);
        assert!((cracks.dissipated() - g2 * face).abs() < 1e-12 * g2 * face);
        // Parted faces let go, and what the crack held is booked.
        assert!(cracks.slip([0, 1], c, c, face, [1.0, 0.0]));
        let mut f = vec![[0.0; 2]; 2];
        cracks.add_forces(&[[0.0, 0.0], [1.0, 0.2 * critical]], &mut f);
        let held = 0.5 * c * face * 0.2 * critical + 0.5 * c * face * 0.8 * 0.2 * critical;
        cracks.add_forces(&[[0.0, 0.0], [1.0 + critical, 0.2 * critical]], &mut f);
        assert!(cracks.pairs.is_empty(), "parted by s_c");
        assert!((cracks.dissipated() - g2 * face - held).abs() < 1e-9 * g2 * face, "booked {} vs {}", cracks.dissipated(), g2 * face + held);
        let mut brittle = CohesiveCracks::new(100.0, None);
        assert!(!brittle.slip([0, 1], c, c, face, [1.0, 0.0]), "no G_II: brittle");
    }
}
