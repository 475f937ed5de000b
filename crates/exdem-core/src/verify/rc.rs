//! Reinforced concrete (DESIGN §3.4a): a bar pulled out of concrete against the closed form of
//! its bond law, and a cantilever column pushed over against a fibre analysis of its section with
//! the same concrete and steel laws.

use std::sync::OnceLock;

use super::section::{Section, SectionPoint, SteelLayer};
use super::{relative, result, Case, CaseResult};
use crate::case::CaseFile;
use crate::error::{Error, Result};
use crate::laws::embedded_bars::BondLaw;
use crate::material::Crushing;

pub fn cases() -> Vec<Case> {
    vec![
        Case { id: "rc.bond_pullout", run: bond_pullout },
        Case { id: "rc.column_pushover", run: column_pushover },
        Case { id: "rc.column_pushover_axial", run: column_pushover_axial },
        Case { id: "rc.column_yield_stiffness", run: column_yield_stiffness },
        Case { id: "rc.mesh_objectivity", run: mesh_objectivity },
        Case { id: "rc.cyclic_column", run: cyclic_column },
    ]
}

/// ∫₀^s τ ds of the envelope (Simpson's rule, 4000 intervals: the kink at s0 costs < 1e-6).
fn bond_work(law: &BondLaw, s: f64) -> f64 {
    let n = 4000;
    let h = s / n as f64;
    let sum: f64 = (0..=n).map(|k| law.envelope(k as f64 * h) * if k == 0 || k == n { 1.0 } else if k % 2 == 1 { 4.0 } else { 2.0 }).sum();
    sum * h / 3.0
}

/// Load at the loaded end of a long elastic bar in rigid concrete at loaded-end slip s:
/// E A s'' = p τ(s), p = 4A/d, so ½ E A s'² = p ∫₀^s τ and P = √(2 E A p ∫₀^s τ ds).
pub fn pullout_load(law: &BondLaw, young: f64, area: f64, diameter: f64, slip: f64) -> f64 {
    (2.0 * young * area * 4.0 * area / diameter * bond_work(law, slip)).sqrt()
}

const PULLOUT_CASE: &str = r#"
title = "bond pull-out"
[model]
plane = "stress"
depth = 0.1
gravity = [0, 0]
[[material]]
name = "concrete"
E = 3e10
nu = 0.2
rho = 2400
compressive_strength = 30e6
[[region]]
name = "block"
material = "concrete"
packing = "hexagonal"
radius = 0.01
rectangle = [0, 0, 1.2, 0.1]
[links]
gap_tolerance = 0.01
[laws.elastic_wave]
[[bars]]
name = "bar"
region = "block"
axis = [[0.0, 0.05], [1.2, 0.05]]
depth = 0.06
cover = 0.02
longitudinal = { area = 1.570795e-4, diameter = 0.02 }
[laws.bars]
yield_stress = 1e10
rupture_strain = 0.2
[[bc]]
group = "block"
kind = "fixed"
[[bc]]
group = "bar.start"
kind = "velocity"
dofs = ["x", "z"]
table = { time = [0, 0.005, 0.1], value = [0, -0.02, -0.02] }
[time]
safety = 0.5
[[stage]]
name = "pull"
duration = 0.08
local_damping = 0.2
"#;

/// rc.bond_pullout: load–slip of the loaded end against the closed form, up to 1.5 mm of slip
/// (past the bond's peak): the largest error over the curve, relative to the peak load.
fn bond_pullout() -> Result<CaseResult> {
    // Two bars 10 mm either side of the axis, each of half the area: together one bar of area A
    // and perimeter 4A/d, pulled at both start nodes.
    let mut p = CaseFile::from_toml(PULLOUT_CASE)?.prepare()?;
    let sim = &mut p.sim;
    sim.damping = p.stages[0].damping;
    let loaded: Vec<usize> = sim.model.groups.get("bar.start").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let node = loaded[0];
    let law = BondLaw::model_code_2010(30e6);
    let (young, area, diameter) = (2e11, 3.14159e-4, 0.02);
    let start = sim.model.elements.reference[node];
    let (mut slips, mut loads, mut closed) = (Vec::new(), Vec::new(), Vec::new());
    let steps = p.stages[0].steps;
    let chunk = (steps / 200).max(1);
    let mut done = 0;
    while done < steps {
        sim.run(chunk)?;
        done += chunk;
        let slip = start[0] - sim.model.elements.position[node][0];
        // The loaded nodes are held: the interaction force on them is the pull, P.
        let load: f64 = loaded.iter().map(|&i| sim.forces.translation[i][0]).sum();
        if slip > 0.0 && slip <= 1.5e-3 {
            slips.push(slip * 1e3);
            loads.push(load / 1e3);
            closed.push(pullout_load(&law, young, area, diameter, slip) / 1e3);
        }
    }
    let peak = closed.iter().cloned().fold(0.0, f64::max);
    let error = loads.iter().zip(&closed).map(|(m, c)| (m - c).abs()).fold(0.0, f64::max) / peak;
    let at_peak = loads.iter().cloned().fold(0.0, f64::max);
    Ok(result(
        "rc.bond_pullout",
        "largest |P − P_closed| over the load–slip curve to 1.5 mm, relative to the closed form's peak",
        "P = √(2 E_s A_s (4 A_s/d_b) ∫₀^s τ(s) ds): long elastic bar in rigid concrete, fib MC2010 bond (pull-out, good bond, f_c = 30 MPa)",
        peak,
        at_peak,
        error,
        0.03,
        vec![("slip_mm".into(), slips), ("load_kN".into(), loads), ("closed_form_kN".into(), closed)],
    ))
}

/// The column of issue 11: L = 3 m, 0.5 × 0.5 m, f_c = 30 MPa, 4 bars of 20 mm (1.25e-3 m²) per
/// face at 50 mm cover, 10 mm stirrup legs (2 × 78.5 mm²) every 100 mm, pushed at the top.
const HEIGHT: f64 = 3.0;
const WIDTH: f64 = 0.5;
const COVER: f64 = 0.05;
const BAR_AREA: f64 = 1.25e-3;
const E_C: f64 = 2.5e10;
const F_C: f64 = 30e6;
const F_T: f64 = 3e6;
const G_F: f64 = 100.0;
const E_S: f64 = 2e11;
const F_Y: f64 = 4e8;
const HARDENING: f64 = 0.01;
/// Rows of elements across the section.
const ROWS: usize = 8;
/// Top displacement of the push (2 % drift).
const PUSH: f64 = 0.06;

/// N = 0.1 f_c A_g (N, compression).
const AXIAL: f64 = 0.1 * F_C * WIDTH * WIDTH;

/// The monotonic push: 75 mm/s eased in over 0.05 s, after 0.1 s for the axial load if any.
fn monotonic(axial: f64) -> Vec<[f64; 2]> {
    let speed = PUSH / 0.8;
    if axial > 0.0 {
        vec![[0.0, 0.0], [0.1, 0.0], [0.15, speed], [0.925, speed]]
    } else {
        vec![[0.0, 0.0], [0.05, speed], [0.825, speed]]
    }
}

/// The column as a case file: the top pushed in x with the velocity table `push` (time, m/s; the
/// run lasts to its last time) and, with `axial` > 0, that load eased in over 0.08 s.
fn column_case(rows: usize, axial: f64, push: &[[f64; 2]]) -> String {
    let r = WIDTH / (2.0 * rows as f64);
    let column = |k: usize| push.iter().map(|p| p[k].to_string()).collect::<Vec<_>>().join(", ");
    format!(
        r#"
title = "RC cantilever column pushover"
[model]
plane = "stress"
depth = {WIDTH}
gravity = [0, 0]
[[material]]
name = "concrete"
E = {E_C}
nu = 0.2
rho = 2400
tensile_strength = {F_T}
cohesion = 6e6
friction_angle = 35
compressive_strength = {F_C}
[[region]]
name = "column"
material = "concrete"
packing = "hexagonal"
radius = {r}
rectangle = [0, 0, {WIDTH}, {HEIGHT}]
[links]
gap_tolerance = 0.01
[laws.element_springs]
linked_pairs = "skip"
[laws.elastic_wave]
breakage = "softening"
fracture_energy = {G_F}
[[bars]]
name = "bars"
region = "column"
axis = [[{half}, 0], [{half}, {HEIGHT}]]
depth = {WIDTH}
cover = {COVER}
longitudinal = {{ area = {BAR_AREA}, diameter = 0.02 }}
transverse = {{ area = 1.57e-4, diameter = 0.01, spacing = 0.1 }}
[laws.bars]
yield_stress = {F_Y}
hardening = {HARDENING}
rupture_strain = 0.1
[[group]]
name = "base"
region = "column"
box = [-1, -1, 1.5, {base}]
[[group]]
name = "top"
region = "column"
box = [-1, {top}, 1.5, 10]
[[bc]]
group = "base"
kind = "fixed"
[[bc]]
group = "bars.start"
kind = "fixed"
[[bc]]
group = "top"
kind = "velocity"
dofs = ["x"]
table = {{ time = [{times}], value = [{speeds}] }}
[[load]]
group = "top"
force = [0, {load}]
table = {{ time = [0, 0.08], value = [0, 1] }}
[time]
safety = 0.5
[[stage]]
name = "push"
duration = {duration}
local_damping = 0.3
"#,
        half = 0.5 * WIDTH,
        base = 1.01 * r,
        top = r + ((HEIGHT - 2.0 * r) / (3f64.sqrt() * r)).floor() * 3f64.sqrt() * r - 0.5 * r,
        times = column(0),
        speeds = column(1),
        load = -axial,
        duration = push.last().map_or(0.0, |p| p[0]),
    )
}

/// Load–displacement of the pushover and the sample at which a longitudinal bar first yields.
struct Pushover {
    top: Vec<f64>,
    load: Vec<f64>,
    first_yield: Option<usize>,
    elements: usize,
    steps: u64,
}

impl Pushover {
    /// The load at sample k averaged over ±6 samples (±0.9 mm of the 60 mm push): the
    /// quasi-static load, without the ringing that each brittle link failure sets off.
    fn smoothed(&self, k: usize) -> f64 {
        let window = &self.load[k.saturating_sub(6)..(k + 7).min(self.load.len())];
        window.iter().sum::<f64>() / window.len() as f64
    }

    fn peak(&self) -> f64 {
        (0..self.load.len()).map(|k| self.smoothed(k)).fold(f64::NEG_INFINITY, f64::max)
    }
}

fn pushover(rows: usize, axial: f64) -> Result<Pushover> {
    pushover_with(rows, axial, &monotonic(axial)).map(|(run, _)| run)
}

/// A pushover by the velocity table `push`, and the energy terms at its end.
fn pushover_with(rows: usize, axial: f64, push: &[[f64; 2]]) -> Result<(Pushover, crate::simulation::Energy)> {
    let mut p = CaseFile::from_toml(&column_case(rows, axial, push))?.prepare()?;
    let sim = &mut p.sim;
    sim.damping = p.stages[0].damping;
    let base: Vec<usize> = sim.model.groups.get("base").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let anchors: Vec<usize> = sim.model.groups.get("bars.start").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let top: Vec<usize> = sim.model.groups.get("top").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let steps = p.stages[0].steps;
    let chunk = (steps / 400).max(1);
    // The longitudinal bars' segments: those along the (vertical) axis.
    let bars = sim.laws.iter().find_map(|l| l.embedded_bars()).ok_or_else(|| Error::Io("the column has no bars".into()))?;
    let x = &sim.model.elements.reference;
    let longitudinal: Vec<usize> = (0..bars.segments().len())
        .filter(|&k| {
            let [a, b] = bars.segments()[k];
            x[a as usize][0] == x[b as usize][0]
        })
        .collect();
    let (mut disp, mut load, mut first_yield) = (Vec::new(), Vec::new(), None);
    let mut done = 0;
    while done < steps {
        sim.run(chunk)?;
        done += chunk;
        let e = &sim.model.elements;
        let u = top.iter().map(|&i| e.position[i][0] - e.reference[i][0]).sum::<f64>() / top.len() as f64;
        // Base shear: the column drags its held base elements and bar anchors along the push.
        let shear = base.iter().chain(&anchors).map(|&i| sim.forces.translation[i][0]).sum::<f64>();
        disp.push(u);
        // The base moment over L: the lateral load and the axial load's P-Δ.
        load.push(shear + axial * u / HEIGHT);
        if first_yield.is_none() {
            let strains = sim.laws.iter().find_map(|l| l.embedded_bars()).map_or(&[][..], |b| b.segment_strains());
            if longitudinal.iter().any(|&k| strains[k] >= F_Y / E_S) {
                first_yield = Some(disp.len() - 1);
            }
        }
    }
    Ok((Pushover { top: disp, load, first_yield, elements: sim.model.elements.len(), steps }, sim.energy()))
}

fn column_run() -> &'static std::result::Result<Pushover, String> {
    static RUN: OnceLock<std::result::Result<Pushover, String>> = OnceLock::new();
    RUN.get_or_init(|| pushover(ROWS, 0.0).map_err(|e| e.to_string()))
}

/// A rectangular RC section with two symmetric layers of bars and the model's concrete and steel
/// laws: the input of a fibre analysis (`member_section`).
#[derive(Clone, Copy, Debug)]
pub struct MemberSection {
    /// Width in the model depth and depth across the member (m).
    pub width: f64,
    pub depth: f64,
    /// Face to the bars' centre (m) and one layer's area (m²).
    pub cover: f64,
    pub bar_area: f64,
    pub concrete_young: f64,
    pub compressive_strength: f64,
    pub tensile_strength: f64,
    pub fracture_energy: f64,
    pub steel_young: f64,
    pub yield_stress: f64,
    pub hardening: f64,
    /// The crushing and cracking band: the element size of the model it is compared with (m).
    pub band: f64,
}

impl MemberSection {
    /// The verification members (0.5 × 0.5 m, the column's laws) at `rows` elements across a
    /// hexagonal packing.
    pub fn verification(rows: usize) -> MemberSection {
        let r = WIDTH / (2.0 * rows as f64);
        MemberSection {
            width: WIDTH,
            depth: WIDTH,
            cover: COVER,
            bar_area: BAR_AREA,
            concrete_young: E_C,
            compressive_strength: F_C,
            tensile_strength: F_T,
            fracture_energy: G_F,
            steel_young: E_S,
            yield_stress: F_Y,
            hardening: HARDENING,
            // The square root of a hexagonal element's area.
            band: (2.0 * r * 3f64.sqrt() * r).sqrt(),
        }
    }
}

/// The section's nominal point (the moment when the extreme compression fibre reaches 0.0035)
/// and its first yield of the tension bars, under the axial load `axial` (N, compression
/// positive): concrete by `Crushing` over the band and linear tension softening with G_f, steel
/// bilinear with the hardening.
pub fn member_section(m: &MemberSection, axial: f64) -> (SectionPoint, Option<SectionPoint>) {
    let crushing = Crushing { strength: m.compressive_strength, peak_strain: 2e-3, fracture_energy: crate::case::default_crushing_energy(m.compressive_strength), residual: 0.1 };
    let concrete = move |eps: f64| {
        if eps < 0.0 {
            -crushing.envelope(m.concrete_young, m.band, -eps)
        } else {
            let crack = m.tensile_strength / m.concrete_young;
            let ultimate = crack + 2.0 * m.fracture_energy / (m.tensile_strength * m.band);
            if eps <= crack {
                m.concrete_young * eps
            } else {
                (m.tensile_strength * (ultimate - eps) / (ultimate - crack)).max(0.0)
            }
        }
    };
    let steel = move |eps: f64| {
        let ey = m.yield_stress / m.steel_young;
        if eps.abs() <= ey {
            m.steel_young * eps
        } else {
            eps.signum() * (m.yield_stress + m.hardening * m.steel_young * (eps.abs() - ey))
        }
    };
    let z = 0.5 * m.depth - m.cover;
    let section = Section { width: m.width, depth: m.depth, fibres: 400, steel: vec![SteelLayer { z, area: m.bar_area }, SteelLayer { z: -z, area: m.bar_area }], concrete: &concrete, steel_law: &steel };
    // Curvatures to 0.2/m scaled by the depth (0.5 m: as the column's analysis).
    let step = 1e-4 * 0.5 / m.depth;
    let curve = section.moment_curvature(-axial, &(1..=2000).map(|k| k as f64 * step).collect::<Vec<_>>());
    let nominal = curve.iter().copied().find(|p| p.top_strain <= -3.5e-3).unwrap_or(*curve.last().expect("a moment–curvature curve"));
    (nominal, section.first_yield(-axial, m.yield_stress / m.steel_young, 0.05 * 0.5 / m.depth, 2000))
}

fn section_reference(rows: usize, axial: f64) -> (SectionPoint, Option<SectionPoint>) {
    member_section(&MemberSection::verification(rows), axial)
}

/// The peak of M_base/L = V + N u/L of a pushover to 2 % drift against M_n/L.
fn column_strength(id: &'static str, run: &Pushover, axial: f64) -> Result<CaseResult> {
    let (nominal, _) = section_reference(ROWS, axial);
    let reference = nominal.moment / HEIGHT;
    let peak = run.peak();
    Ok(result(
        id,
        &format!("peak base moment over L (N), V + N·u/L averaged over ±0.9 mm of push, of the cantilever to 2 % drift at N = {:.0} kN, {ROWS} rows, {} elements and bar nodes, {} steps", axial / 1e3, run.elements, run.steps),
        "M_n/L, M_n from a fibre analysis of the section with the same concrete (crushing, G_f) and steel laws at an extreme fibre strain of 0.0035",
        reference,
        peak,
        relative(peak, reference),
        0.15,
        vec![("top_mm".into(), run.top.iter().map(|u| u * 1e3).collect()), ("load_kN".into(), run.load.iter().map(|f| f / 1e3).collect())],
    ))
}

/// rc.column_pushover: N = 0.
fn column_pushover() -> Result<CaseResult> {
    let run = column_run().as_ref().map_err(|e| Error::Io(e.clone()))?;
    column_strength("rc.column_pushover", run, 0.0)
}

/// rc.column_pushover_axial: N = 0.1 f_c A_g.
fn column_pushover_axial() -> Result<CaseResult> {
    column_strength("rc.column_pushover_axial", &pushover(ROWS, AXIAL)?, AXIAL)
}

/// rc.column_yield_stiffness: secant stiffness to the first yield of a bar against the cracked
/// section, K = 3 (M_y/φ_y)/L³.
fn column_yield_stiffness() -> Result<CaseResult> {
    let run = column_run().as_ref().map_err(|e| Error::Io(e.clone()))?;
    let (_, yield_point) = section_reference(ROWS, 0.0);
    let y = yield_point.ok_or_else(|| Error::Io("the section never yields".into()))?;
    let reference = 3.0 * (y.moment / y.curvature) / HEIGHT.powi(3);
    let measured = match run.first_yield {
        Some(k) if run.top[k] > 0.0 => run.smoothed(k) / run.top[k],
        _ => 0.0,
    };
    Ok(result(
        "rc.column_yield_stiffness",
        "secant stiffness (N/m) of the cantilever to the first yield of a longitudinal bar (load averaged over ±0.9 mm of push)",
        "3 E I_cr / L³ with E I_cr = M_y/φ_y at first yield of the fibre section",
        reference,
        measured,
        relative(measured, reference),
        0.30,
        vec![],
    ))
}

/// rc.mesh_objectivity: the column's peak load (N = 0, to 2 % drift) at 6, 8 and 10 rows; the
/// largest deviation from their mean.
fn mesh_objectivity() -> Result<CaseResult> {
    let eight = column_run().as_ref().map_err(|e| Error::Io(e.clone()))?;
    let peaks = [pushover(6, 0.0)?.peak(), eight.peak(), pushover(10, 0.0)?.peak()];
    let mean = peaks.iter().sum::<f64>() / 3.0;
    let spread = peaks.iter().map(|p| relative(*p, mean)).fold(0.0, f64::max);
    Ok(result(
        "rc.mesh_objectivity",
        "largest deviation of the column's peak load (N = 0, to 2 % drift) at 6, 8 and 10 rows from their mean",
        "their mean",
        mean,
        peaks.iter().cloned().fold(0.0, f64::max),
        spread,
        0.10,
        vec![("rows".into(), vec![6.0, 8.0, 10.0]), ("peak_kN".into(), peaks.iter().map(|p| p / 1e3).collect())],
    ))
}

/// A velocity table (time, m/s) that moves through `targets` (m) from 0 at `speed`, each
/// reversal eased over `ease` seconds (linear through zero, so each target is met exactly).
fn cyclic_table(targets: &[f64], speed: f64, ease: f64) -> Vec<[f64; 2]> {
    let (mut table, mut t, mut at) = (vec![[0.0, 0.0]], 0.0, 0.0);
    for &target in targets {
        let (travel, sign) = ((target - at).abs(), (target - at).signum());
        let cruise = travel / speed - 0.5 * ease;
        table.push([t + 0.5 * ease, sign * speed]);
        table.push([t + 0.5 * ease + cruise, sign * speed]);
        t += ease + cruise;
        table.push([t, 0.0]);
        at = target;
    }
    table
}

/// rc.cyclic_column: one cycle each to ±0.5, 1, 2 and 4 % drift at N = 0 (6 rows): the energy
/// books — the work put in against what is stored and what the laws book as dissipated (cracks,
/// bar steel and bond, crushing, damping) — and the pinching of the last loop.
fn cyclic_column() -> Result<CaseResult> {
    let drifts = [0.005, 0.01, 0.02, 0.04];
    let targets: Vec<f64> = drifts.iter().flat_map(|d| [d * HEIGHT, -d * HEIGHT]).chain([0.0]).collect();
    let (run, e) = pushover_with(6, 0.0, &cyclic_table(&targets, 0.3, 0.04))?;
    let booked = e.kinetic + e.elastic + e.fracture_dissipated + e.plastic_dissipated + e.damping_dissipated;
    let unbooked = (e.boundary_work - booked).abs() / e.boundary_work;
    // Pinching: the load where the last loop crosses zero displacement going from +4 % to −4 %,
    // against the loop's peak (an elastic–plastic loop crosses at about its yield load).
    let last = run.top.iter().rposition(|&u| u >= 0.99 * targets[6]).unwrap_or(0);
    let peak = run.load[last..].iter().chain(&run.load[..last]).cloned().fold(0.0, f64::max);
    let crossing = (last..run.top.len().saturating_sub(1)).find(|&k| run.top[k] >= 0.0 && run.top[k + 1] < 0.0).map_or(f64::NAN, |k| run.load[k].abs());
    let pinching = crossing / peak;
    let mut r = result(
        "rc.cyclic_column",
        &format!(
            "|work in − (stored + booked dissipation)| / work in over a cyclic pushover to ±0.5, 1, 2, 4 % drift (6 rows, {} steps); booked: cracks {:.1} %, bars and crushing {:.1} %, damping {:.1} % of the work; pinching |V(u = 0)|/V_max of the last loop {pinching:.2}",
            run.steps,
            100.0 * e.fracture_dissipated / e.boundary_work,
            100.0 * e.plastic_dissipated / e.boundary_work,
            100.0 * e.damping_dissipated / e.boundary_work
        ),
        "0: the work of the push (boundary work) is stored or booked; a pinched loop crosses zero displacement below 0.7 V_max (a kinematic-hardening loop without pinching crosses near −V_y ≈ 0.9 V_max)",
        0.0,
        unbooked,
        unbooked,
        0.02,
        vec![("top_mm".into(), run.top.iter().map(|u| u * 1e3).collect()), ("load_kN".into(), run.load.iter().map(|f| f / 1e3).collect())],
    );
    r.passed = r.passed && pinching < 0.7;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pullout_closed_form_has_the_energy_integral_of_the_envelope() {
        // On the power branch from 0 (ignoring the short secant start) ∫τ = τ_max s1/(1+α) (s/s1)^(1+α).
        let law = BondLaw::model_code_2010(30e6);
        let s = 0.8e-3;
        let exact = law.tau_max * law.s1 / 1.4 * (s / law.s1).powf(1.4);
        assert!(relative(bond_work(&law, s), exact) < 2e-3, "{} vs {exact}", bond_work(&law, s));
    }

    #[test]
    fn the_cyclic_table_meets_each_target() {
        let table = cyclic_table(&[0.015, -0.015, 0.0], 0.3, 0.04);
        // Integrate the piecewise-linear velocity: the displacement at each zero-velocity point.
        let mut u = 0.0;
        let mut at_rest = Vec::new();
        for w in table.windows(2) {
            u += 0.5 * (w[0][1] + w[1][1]) * (w[1][0] - w[0][0]);
            if w[1][1] == 0.0 {
                at_rest.push(u);
            }
        }
        for (got, want) in at_rest.iter().zip([0.015, -0.015, 0.0]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn rc_bond_pullout() {
        super::super::check("rc.bond_pullout");
    }
}
