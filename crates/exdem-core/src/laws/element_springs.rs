//! Element springs: plain DEM contact between overlapping discs and between discs and walls.
//!
//! Normal: f_n = max(0, k_n δ + c_n δ̇), δ = r_i + r_j − |x_j − x_i| (compression only), with the
//! dashpot c_n = 2 ζ √(m_eff k_n). Tangential: incremental spring f_t += k_s v_t dt, where
//! v_t = (v_j − v_i)·t − (r_i ω_i + r_j ω_j) is the rotation-consistent sliding velocity, capped by
//! Coulomb |f_t| ≤ μ f_n + C. Force on i: −f_n n + f_t t; moments M_i = r_i f_t, M_j = r_j f_t.
//! Walls are discs of infinite mass and zero radius at the closest point of the segment.

use rayon::prelude::*;

use super::{Dofs, Interaction, LawEnergy, LineSet};
use crate::contact::VerletList;
use crate::geom::{add, dot, norm, perp, scale, sub, Vec2};
use crate::model::Model;

/// Settings of the element-spring law.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ElementSpringParams {
    /// Normal stiffness k_n (N/m per model depth); `None`: k_n = E* l with E* = 2 E_i E_j / (E_i + E_j).
    pub normal_stiffness: Option<f64>,
    /// k_s / k_n.
    pub shear_ratio: f64,
    /// Verlet skin (m): pairs closer than this are tracked between list rebuilds.
    pub skin: f64,
}

/// Constants of one material pair (or material–wall pair).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairConstants {
    pub kn: f64,
    pub ks: f64,
    pub mu: f64,
    /// Cohesion stress (Pa); the shear cap adds C = c · l · 2 r_eff.
    pub cohesion: f64,
    pub zeta: f64,
}

#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct PairResult {
    force_on_i: Vec2,
    moment_i: f64,
    moment_j: f64,
    normal_force: f64,
    elastic: f64,
}

#[derive(serde::Serialize, serde::Deserialize)]
pub struct ElementSprings {
    params: ElementSpringParams,
    n_materials: usize,
    table: Vec<PairConstants>,
    list: VerletList,
    shear: Vec<f64>,
    wall_shear: Vec<f64>,
    /// Dashpot coefficient of each disc pair.
    dashpot: Vec<f64>,
    /// Leave out pairs joined by an intact link (a continuum law carries them until the link breaks).
    skip_linked: bool,
    /// Per disc pair: joined by an intact link (only kept when `skip_linked`).
    linked: Vec<bool>,
    results: Vec<PairResult>,
    /// CSR: contacts of element e are `incidence[incidence_offset[e]..incidence_offset[e+1]]` as
    /// (pair index, whether e is the pair's first element).
    incidence_offset: Vec<u32>,
    incidence: Vec<(u32, bool)>,
    elastic: f64,
    wall_work: f64,
}

/// Pairs per parallel chunk; fixed so that sums come out the same for any thread count.
const CHUNK: usize = 1024;

impl ElementSprings {
    pub fn new(model: &Model, params: ElementSpringParams) -> ElementSprings {
        let n_materials = model.materials.len();
        let mut table = Vec::with_capacity(n_materials * n_materials);
        for a in &model.materials {
            for b in &model.materials {
                let kn = params
                    .normal_stiffness
                    .unwrap_or(2.0 * a.youngs_modulus * b.youngs_modulus / (a.youngs_modulus + b.youngs_modulus) * model.depth);
                table.push(PairConstants {
                    kn,
                    ks: params.shear_ratio * kn,
                    mu: a.friction_angle.min(b.friction_angle).to_radians().tan(),
                    cohesion: a.cohesion.min(b.cohesion),
                    zeta: 0.5 * (a.damping_ratio + b.damping_ratio),
                });
            }
        }
        ElementSprings {
            list: VerletList::new(params.skin),
            params,
            n_materials,
            table,
            shear: Vec::new(),
            wall_shear: Vec::new(),
            dashpot: Vec::new(),
            skip_linked: false,
            linked: Vec::new(),
            results: Vec::new(),
            incidence_offset: Vec::new(),
            incidence: Vec::new(),
            elastic: 0.0,
            wall_work: 0.0,
        }
    }

    /// Contact only between elements not joined by an intact link: with a continuum law (the
    /// elastic-wave law) the link carries the pair, and the element springs take over when it breaks.
    pub fn skipping_linked_pairs(mut self) -> ElementSprings {
        self.skip_linked = true;
        self
    }

    fn mark_linked(&mut self, model: &Model) {
        let links = &model.links;
        self.linked = if !self.skip_linked || links.is_empty() {
            vec![false; self.list.pairs.len()]
        } else {
            self.list
                .pairs
                .iter()
                .map(|&[i, j]| {
                    let (from, to) = (links.offset[i as usize] as usize, links.offset[i as usize + 1] as usize);
                    (from..to).any(|s| links.neighbour[s] == j && links.state[links.link[s] as usize] != crate::model::LinkState::Broken)
                })
                .collect()
        };
    }

    pub fn constants(&self, ma: usize, mb: usize) -> PairConstants {
        self.table[ma * self.n_materials + mb]
    }

    pub fn params(&self) -> &ElementSpringParams {
        &self.params
    }

    /// Number of disc–disc pairs currently overlapping.
    pub fn contact_count(&self) -> usize {
        self.results.iter().filter(|r| r.normal_force > 0.0).count()
    }

    /// Carry tangential force history over a list rebuild (both lists are sorted).
    fn remap(old_pairs: &[[u32; 2]], old: &[f64], new_pairs: &[[u32; 2]]) -> Vec<f64> {
        let mut out = vec![0.0; new_pairs.len()];
        let mut k = 0;
        for (slot, p) in out.iter_mut().zip(new_pairs) {
            while k < old_pairs.len() && old_pairs[k] < *p {
                k += 1;
            }
            if k < old_pairs.len() && old_pairs[k] == *p {
                *slot = old[k];
            }
        }
        out
    }

    fn rebuild_incidence(&mut self, n: usize) {
        let mut offset = vec![0u32; n + 1];
        for &[i, j] in &self.list.pairs {
            offset[i as usize + 1] += 1;
            offset[j as usize + 1] += 1;
        }
        for e in 0..n {
            offset[e + 1] += offset[e];
        }
        let mut fill = offset.clone();
        self.incidence = vec![(0, false); 2 * self.list.pairs.len()];
        for (k, &[i, j]) in self.list.pairs.iter().enumerate() {
            for (e, first) in [(i, true), (j, false)] {
                self.incidence[fill[e as usize] as usize] = (k as u32, first);
                fill[e as usize] += 1;
            }
        }
        self.incidence_offset = offset;
    }

    fn refresh_list(&mut self, model: &Model) {
        let e = &model.elements;
        if !self.list.is_stale(&e.position, &model.walls) {
            return;
        }
        let (old_pairs, old_walls) = (std::mem::take(&mut self.list.pairs), std::mem::take(&mut self.list.wall_pairs));
        self.list.rebuild(&e.position, &e.radius, &model.walls);
        if e.bar_node.iter().any(|&b| b) {
            self.list.pairs.retain(|&[i, j]| !e.bar_node[i as usize] && !e.bar_node[j as usize]);
            self.list.wall_pairs.retain(|&[_, i]| !e.bar_node[i as usize]);
        }
        self.shear = Self::remap(&old_pairs, &self.shear, &self.list.pairs);
        self.wall_shear = Self::remap(&old_walls, &self.wall_shear, &self.list.wall_pairs);
        self.results = vec![PairResult::default(); self.list.pairs.len()];
        // Dashpot coefficients c_n = 2ζ√(m_eff k_n) depend only on the pair: compute them once per build.
        self.dashpot = self
            .list
            .pairs
            .iter()
            .map(|&[i, j]| {
                let (i, j) = (i as usize, j as usize);
                let k = self.constants(e.material[i] as usize, e.material[j] as usize);
                2.0 * k.zeta * (k.kn * e.mass[i] * e.mass[j] / (e.mass[i] + e.mass[j])).sqrt()
            })
            .collect();
        self.rebuild_incidence(e.len());
        self.mark_linked(model);
    }

    /// y += K v over the tracked pairs; `touching_only` leaves out pairs that do not overlap now.
    fn stiffness_product(&self, model: &Model, v: &Dofs, y: &mut Dofs, touching_only: bool) {
        let e = &model.elements;
        let mut pair = |i: usize, j: Option<usize>, normal: Vec2, kc: &PairConstants| {
            let t = perp(normal);
            let (uj, thj, rj) = match j {
                Some(j) => (v.translation[j], v.rotation[j], e.radius[j]),
                None => ([0.0; 2], 0.0, 0.0),
            };
            let du = sub(uj, v.translation[i]);
            let sn = dot(du, normal);
            let ks = if kc.mu > 0.0 || kc.cohesion > 0.0 { kc.ks } else { 0.0 };
            let st = dot(du, t) - e.radius[i] * v.rotation[i] - rj * thj;
            let g = add(scale(normal, kc.kn * sn), scale(t, ks * st));
            y.translation[i] = sub(y.translation[i], g);
            y.rotation[i] -= ks * st * e.radius[i];
            if let Some(j) = j {
                y.translation[j] = add(y.translation[j], g);
                y.rotation[j] -= ks * st * rj;
            }
        };
        for (&[i, j], &linked) in self.list.pairs.iter().zip(&self.linked) {
            let (i, j) = (i as usize, j as usize);
            let d = sub(e.position[j], e.position[i]);
            let dist = norm(d);
            if !linked && dist > 0.0 && (!touching_only || dist < e.radius[i] + e.radius[j]) {
                pair(i, Some(j), scale(d, 1.0 / dist), &self.constants(e.material[i] as usize, e.material[j] as usize));
            }
        }
        for &[w, i] in &self.list.wall_pairs {
            let (wall, i) = (&model.walls[w as usize], i as usize);
            let d = sub(wall.closest_point(e.position[i]), e.position[i]);
            let dist = norm(d);
            if wall.active && dist > 0.0 && (!touching_only || dist < e.radius[i]) {
                pair(i, None, scale(d, 1.0 / dist), &self.constants(e.material[i] as usize, wall.material));
            }
        }
    }
}

/// One contact: the other body seen from element i. For a wall, `r_j = 0`, `omega_j = 0`, `v_j` its velocity.
struct Contact {
    normal: Vec2,
    overlap: f64,
    dv: Vec2,
    spin: f64,
    r_eff: f64,
    /// Dashpot coefficient c_n.
    dashpot: f64,
}

/// Normal and tangential forces of one contact; updates the tangential history in place.
fn contact_forces(c: &Contact, k: &PairConstants, depth: f64, dt: f64, shear: &mut f64) -> PairResult {
    if c.overlap <= 0.0 {
        *shear = 0.0;
        return PairResult::default();
    }
    let t = perp(c.normal);
    let vn = dot(c.dv, c.normal);
    let vt = dot(c.dv, t) - c.spin;
    let cn = c.dashpot;
    let spring = k.kn * c.overlap;
    let fnormal = (spring - cn * vn).max(0.0);
    let mut ft = *shear + k.ks * vt * dt;
    let cap = k.mu * fnormal + k.cohesion * depth * 2.0 * c.r_eff;
    if ft.abs() > cap {
        ft = cap.copysign(ft);
    }
    *shear = ft;
    let elastic = 0.5 * k.kn * c.overlap * c.overlap + if k.ks > 0.0 { 0.5 * ft * ft / k.ks } else { 0.0 };
    PairResult {
        force_on_i: add(scale(c.normal, -fnormal), scale(t, ft)),
        moment_i: 0.0,
        moment_j: 0.0,
        normal_force: fnormal,
        elastic,
    }
}

impl Interaction for ElementSprings {
    fn saved(&self) -> super::SavedLawRef<'_> {
        super::SavedLawRef::ElementSprings(self)
    }

    fn name(&self) -> &'static str {
        "element_springs"
    }

    fn add_forces(&mut self, model: &Model, dt: f64, out: &mut Dofs) {
        self.refresh_list(model);
        let e = &model.elements;
        let (table, nm, depth) = (&self.table, self.n_materials, model.depth);
        let (pairs, dashpot, linked) = (&self.list.pairs, &self.dashpot, &self.linked);
        let sums: Vec<f64> = self
            .results
            .par_chunks_mut(CHUNK)
            .zip(self.shear.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(chunk, (results, shear))| {
                let mut sum = 0.0;
                for (k, (res, ft)) in results.iter_mut().zip(shear.iter_mut()).enumerate() {
                    let [i, j] = pairs[chunk * CHUNK + k].map(|v| v as usize);
                    if linked[chunk * CHUNK + k] {
                        *ft = 0.0;
                        *res = PairResult::default();
                        continue;
                    }
                    let d = sub(e.position[j], e.position[i]);
                    let dist = norm(d);
                    let (ri, rj) = (e.radius[i], e.radius[j]);
                    let normal = if dist > 0.0 { scale(d, 1.0 / dist) } else { [1.0, 0.0] };
                    let c = Contact {
                        normal,
                        overlap: ri + rj - dist,
                        dv: sub(e.velocity[j], e.velocity[i]),
                        spin: ri * e.angular_velocity[i] + rj * e.angular_velocity[j],
                        r_eff: ri * rj / (ri + rj),
                        dashpot: dashpot[chunk * CHUNK + k],
                    };
                    let kc = &table[e.material[i] as usize * nm + e.material[j] as usize];
                    let mut r = contact_forces(&c, kc, depth, dt, ft);
                    let ft_now = *ft;
                    r.moment_i = ri * ft_now;
                    r.moment_j = rj * ft_now;
                    sum += r.elastic;
                    *res = r;
                }
                sum
            })
            .collect();
        let mut elastic: f64 = sums.iter().sum();
        let (results, offset, incidence) = (&self.results, &self.incidence_offset, &self.incidence);
        out.translation
            .par_iter_mut()
            .zip(out.rotation.par_iter_mut())
            .enumerate()
            .for_each(|(el, (f, m))| {
                for &(k, first) in &incidence[offset[el] as usize..offset[el + 1] as usize] {
                    let r = &results[k as usize];
                    if first {
                        *f = add(*f, r.force_on_i);
                        *m += r.moment_i;
                    } else {
                        *f = sub(*f, r.force_on_i);
                        *m += r.moment_j;
                    }
                }
            });
        // Walls: few pairs, done serially.
        for (&[w, i], ft) in self.list.wall_pairs.iter().zip(self.wall_shear.iter_mut()) {
            let (wall, i) = (&model.walls[w as usize], i as usize);
            let p = e.position[i];
            let d = sub(wall.closest_point(p), p);
            let dist = norm(d);
            let normal = if dist > 0.0 { scale(d, 1.0 / dist) } else { perp(sub(wall.a, wall.b)) };
            let kc = &table[e.material[i] as usize * nm + wall.material];
            let c = Contact {
                normal: if dist > 0.0 { normal } else { scale(normal, 1.0 / norm(normal)) },
                overlap: if wall.active { e.radius[i] - dist } else { 0.0 },
                dv: sub(wall.velocity, e.velocity[i]),
                spin: e.radius[i] * e.angular_velocity[i],
                r_eff: e.radius[i],
                dashpot: 2.0 * kc.zeta * (e.mass[i] * kc.kn).sqrt(),
            };
            let r = contact_forces(&c, kc, depth, dt, ft);
            out.translation[i] = add(out.translation[i], r.force_on_i);
            out.rotation[i] += e.radius[i] * *ft;
            elastic += r.elastic;
            self.wall_work += dot(r.force_on_i, wall.velocity) * dt;
        }
        self.elastic = elastic;
    }

    fn energy(&self) -> LawEnergy {
        LawEnergy { elastic: self.elastic, wall_work: self.wall_work, ..Default::default() }
    }

    fn add_stiffness_product(&self, model: &Model, v: &Dofs, y: &mut Dofs) {
        self.stiffness_product(model, v, y, false);
    }

    fn add_damping_product(&self, model: &Model, v: &Dofs, y: &mut Dofs) {
        self.stiffness_product(model, v, y, true);
    }

    fn max_pair_stiffness(&self, _model: &Model) -> f64 {
        self.table.iter().map(|k| k.kn.max(k.ks)).fold(0.0, f64::max)
    }

    fn lines(&self, out: &mut LineSet) {
        for (p, r) in self.list.pairs.iter().zip(&self.results) {
            if r.normal_force > 0.0 {
                out.lines.push(*p);
                out.kind.push(1);
                out.normal_force.push(r.normal_force);
                out.state.push(-1);
            }
        }
    }

    fn walls_changed(&mut self) {
        self.list.invalidate();
    }

    fn links_changed(&mut self, model: &Model) {
        self.mark_linked(model);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::test_material;

    fn two_discs(gap: f64) -> Model {
        let mut m = Model::new(vec![test_material()]);
        m.elements.push([0.0, 0.0], 1.0, 1.0, 0, 0, 1000.0, 1.0);
        m.elements.push([2.0 + gap, 0.0], 1.0, 1.0, 0, 0, 1000.0, 1.0);
        m
    }

    fn law(m: &Model) -> ElementSprings {
        ElementSprings::new(m, ElementSpringParams { normal_stiffness: Some(1000.0), shear_ratio: 0.5, skin: 0.1 })
    }

    #[test]
    fn normal_force_matches_hand_value_and_is_compression_only() {
        let mut m = two_discs(-0.01);
        let mut l = law(&m);
        let mut f = Dofs::zeros(2);
        l.add_forces(&m, 1e-3, &mut f);
        // k_n δ = 1000 × 0.01 = 10 N pushing the discs apart.
        assert!((f.translation[0][0] + 10.0).abs() < 1e-12 && (f.translation[1][0] - 10.0).abs() < 1e-12);
        assert!((l.energy().elastic - 0.5 * 1000.0 * 1e-4).abs() < 1e-15);
        // Separated by a gap inside the skin: no attraction.
        m.elements.position[1][0] = 2.05;
        let mut f = Dofs::zeros(2);
        l.add_forces(&m, 1e-3, &mut f);
        assert_eq!(f.translation[1], [0.0, 0.0]);
    }

    #[test]
    fn tangential_spring_uses_rotation_consistent_slip_and_caps_at_coulomb() {
        let mut m = two_discs(-0.01);
        let mut l = law(&m);
        // Disc 0 spins: v_t = −r ω = −0.1 m/s, so after dt = 0.01 s, f_t = k_s v_t dt = 500 × −0.001.
        m.elements.angular_velocity[0] = 0.1;
        let mut f = Dofs::zeros(2);
        l.add_forces(&m, 0.01, &mut f);
        let ft = -0.5;
        // t = (0, 1) for n = (1, 0): force on disc 0 is f_t t.
        assert!((f.translation[0][1] - ft).abs() < 1e-12 && (f.translation[1][1] + ft).abs() < 1e-12);
        assert!((f.rotation[0] - ft).abs() < 1e-12 && (f.rotation[1] - ft).abs() < 1e-12);
        // A large spin saturates at μ f_n = tan 30° × 10 N.
        m.elements.angular_velocity[0] = 1e3;
        let mut f = Dofs::zeros(2);
        l.add_forces(&m, 0.01, &mut f);
        let cap = 30f64.to_radians().tan() * 10.0;
        assert!((f.translation[0][1].abs() - cap).abs() < 1e-12);
    }

    #[test]
    fn stiffness_product_is_the_derivative_of_the_forces() {
        let m0 = two_discs(-0.01);
        let mut l = law(&m0);
        let mut f0 = Dofs::zeros(2);
        l.add_forces(&m0, 1e-3, &mut f0);
        let mut v = Dofs::zeros(2);
        v.translation[1] = [1e-7, 0.0];
        let mut y = Dofs::zeros(2);
        l.add_stiffness_product(&m0, &v, &mut y);
        // Normal stiffness: moving disc 1 by +h along n changes its force by −k_n h.
        assert!((y.translation[1][0] - 1000.0 * 1e-7).abs() < 1e-15);
        assert!((y.translation[0][0] + 1000.0 * 1e-7).abs() < 1e-15);
    }

    #[test]
    fn forces_are_bit_identical_for_any_thread_count() {
        use crate::simulation::Simulation;
        // 60 × 40 discs pressed together, moving: more pairs than one parallel chunk.
        let run = |threads: usize| {
            let mut m = Model::new(vec![test_material()]);
            for k in 0..2400 {
                let (row, col) = (k / 60, k % 60);
                m.elements.push([1.99 * col as f64 + (row % 2) as f64, 1.72 * row as f64], 1.0, 3.0, 0, 0, 1000.0, 1.0);
            }
            for (k, v) in m.elements.velocity.iter_mut().enumerate() {
                *v = [((k * 37) % 11) as f64 * 0.01, ((k * 17) % 7) as f64 * -0.01];
            }
            let l = law(&m);
            let mut sim = Simulation::new(m, vec![Box::new(l)], vec![], [0.0, -9.81], 1e-3).unwrap();
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| sim.run(50)).unwrap();
            (sim.model.elements.position.clone(), sim.model.elements.angular_velocity.clone())
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(3));
    }

    #[test]
    fn linked_pairs_are_left_to_the_continuum_until_the_link_breaks() {
        let mut m = two_discs(-0.01);
        m.links = crate::model::Links::build(&m.elements, 0.05);
        let mut l = law(&m).skipping_linked_pairs();
        let mut f = Dofs::zeros(2);
        l.add_forces(&m, 1e-3, &mut f);
        assert_eq!(f.translation[0], [0.0, 0.0]);
        m.links.break_link(0, crate::model::FailureMode::Tension, 0.0);
        l.links_changed(&m);
        let mut f = Dofs::zeros(2);
        l.add_forces(&m, 1e-3, &mut f);
        assert!((f.translation[0][0] + 10.0).abs() < 1e-12);
    }
}
