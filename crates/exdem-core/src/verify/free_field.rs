//! Verification of the free-field sides of a 2-D section (`seismic.free_field`): a uniform
//! section with free-field sides under a compliant-base input moves as the tied 1-D column, and a
//! wave radiated from the middle of its surface leaves through the free-field sides.

use std::f64::consts::PI;

use serde_json::{json, Value};

use super::seismic::{prepare, strip, H};
use super::{result, Case, CaseResult};
use crate::case::Prepared;
use crate::error::Result;

pub fn cases() -> Vec<Case> {
    vec![Case { id: "seismic.free_field", run: free_field }]
}

/// Rows above the base row (h = 0.41 m, 29 rows per S wavelength at 2.5 f_c) and elements a row
/// of the section (45 m wide) and of the tied reference column (90 m wide, so that what its tied
/// sides send inwards reaches its centre late and weak). The sides' one-sided stars make the error
/// first order in h: with 24 rows (section 64, column 128 a row) the sides are off by 3.3 %.
const ROWS: usize = 48;
const SECTION: usize = 96;
const COLUMN: usize = 192;

/// Ricker wavelet of centre frequency 4 Hz peaking at 0.3 s.
fn ricker(t: f64) -> f64 {
    let s = (PI * 4.0 * (t - 0.3)).powi(2);
    (1.0 - 2.0 * s) * (-s).exp()
}

#[derive(Clone, Copy, PartialEq)]
enum Sides {
    /// The two side columns tied (a 1-D column).
    Tied,
    /// Free-field columns beside the `left` and `right` groups.
    FreeField,
}

/// The strip's case with a compliant base (`base`: the base's absorbing edge) and the sides.
fn case(per_row: usize, base: Value, sides: Sides) -> Value {
    let mut extra = json!({"time": {"safety": 0.5}, "absorbing": [base]});
    if sides == Sides::FreeField {
        extra["tie"] = json!([]);
        extra["free_field"] = json!([{"group": "left", "normal": "-x"}, {"group": "right", "normal": "+x"}]);
    }
    strip(ROWS, per_row, extra)
}

/// Horizontal surface velocity histories of a strip under a Ricker outcrop velocity at its
/// compliant base: the top row's elements `picks` (index pairs, averaged) each step.
fn shaken(per_row: usize, sides: Sides, picks: &[[usize; 2]], duration: f64) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let times: Vec<f64> = (0..=2000).map(|k| k as f64 * 1e-3).collect();
    let velocity: Vec<f64> = times.iter().map(|&t| 1e-3 * ricker(t)).collect();
    let base = json!({"group": "base", "normal": "-z", "input_x": {"time": times, "value": velocity}});
    let mut p = prepare(&case(per_row, base, sides))?;
    let top: Vec<usize> = p.sim.model.groups.get("top").expect("strip group").iter().map(|&i| i as usize).collect();
    let (mut time, mut v) = (vec![], vec![vec![]; picks.len()]);
    while p.sim.time < duration {
        p.sim.step()?;
        time.push(p.sim.time);
        for (series, [a, b]) in v.iter_mut().zip(picks) {
            let e = &p.sim.model.elements;
            series.push(0.5 * (e.velocity[top[*a]][0] + e.velocity[top[*b]][0]));
        }
    }
    Ok((time, v))
}

/// Energy left in a strip (kinetic + elastic, over the energy given) after a vertical velocity
/// pulse in the middle of its surface has had time to leave through a quiet base and the sides.
fn radiated(per_row: usize, sides: Sides, duration: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut p: Prepared = prepare(&case(per_row, json!({"group": "base", "normal": "-z"}), sides))?;
    let e = &mut p.sim.model.elements;
    let centre = 0.5 * e.reference.iter().map(|x| x[0]).fold(0.0, f64::max);
    let width = 2.0;
    for i in 0..e.len() {
        let [x, z] = e.reference[i];
        e.velocity[i][1] = -1e-3 * (-((x - centre).powi(2) + (z - H).powi(2)) / (width * width)).exp();
    }
    let start = p.sim.energy().kinetic;
    let (mut time, mut left) = (vec![], vec![]);
    while p.sim.time < duration {
        p.sim.step()?;
        let en = p.sim.energy();
        time.push(p.sim.time);
        left.push((en.kinetic + en.elastic) / start);
    }
    Ok((time, left))
}

fn free_field() -> Result<CaseResult> {
    // 1. The section passes the 1-D motion: surface velocity at its left and right edges and at
    // its centre against the tied column's centre, over the pulse's way up, back down and out.
    let duration = 0.75;
    let (time, reference) = shaken(COLUMN, Sides::Tied, &[[COLUMN / 2 - 1, COLUMN / 2], [0, 0], [COLUMN - 1, COLUMN - 1]], duration)?;
    let picks = [[0, 0], [SECTION / 2 - 1, SECTION / 2], [SECTION - 1, SECTION - 1]];
    let (_, section) = shaken(SECTION, Sides::FreeField, &picks, duration)?;
    let peak = reference[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let misfit = |s: &[f64]| s.iter().zip(&reference[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / peak;
    let errors: Vec<f64> = section.iter().map(|s| misfit(s)).collect();
    let pass_through = errors.iter().cloned().fold(0.0, f64::max);
    // For comparison: the tied column's own edges against its centre.
    let tied_edges = [misfit(&reference[1]), misfit(&reference[2])];

    // 2. A surface pulse at the centre: energy left once its waves have crossed the sides.
    let out = 0.35;
    let (t_rad, left_ff) = radiated(SECTION, Sides::FreeField, out)?;
    let (_, left_tied) = radiated(SECTION, Sides::Tied, out)?;
    let reflected = *left_ff.last().unwrap();
    // One verdict for both targets: the reflected fraction (tolerance 10 %) scaled by 2/10 to the
    // pass-through tolerance (2 % of the peak).
    let error = pass_through.max(reflected * 0.02 / 0.10);
    Ok(result(
        "seismic.free_field",
        "free-field sides of a 2-D section (20 m uniform soil, 49 rows × 96, 46 m wide, elastic-wave law, compliant base): largest surface-velocity difference at the left edge, centre and right edge from the tied 1-D column under a Ricker outcrop input, relative to its peak (tolerance 2 %); and the energy fraction left after a surface pulse at the centre has radiated out (tolerance 10 %, scaled by 2/10 into one error)",
        "the centre of the tied 1-D column (same rows, 192 elements a row), and full transmission through the sides",
        0.0,
        pass_through,
        error,
        0.02,
        vec![
            ("time".into(), time),
            ("column".into(), reference[0].clone()),
            ("left".into(), section[0].clone()),
            ("centre".into(), section[1].clone()),
            ("right".into(), section[2].clone()),
            ("column_left".into(), reference[1].clone()),
            ("errors".into(), errors),
            ("tied_edge_errors".into(), tied_edges.to_vec()),
            ("radiation_time".into(), t_rad),
            ("energy_left_free_field".into(), left_ff),
            ("energy_left_tied".into(), left_tied),
        ],
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seismic_free_field() {
        super::super::check("seismic.free_field");
    }

    /// Largest horizontal displacement of a side element over the largest settlement after a
    /// gravity stage to equilibrium on a fixed base (12 rows × 24), with `sides` added to the case;
    /// and the change of the energy balance over the stage with the boundary work done.
    fn side_bulge(sides: Value) -> (f64, f64, f64) {
        let mut case = strip(12, 24, with_keys(json!({"model": {"plane": "strain", "gravity": [0.0, -9.81]}, "bc": [{"group": "base", "kind": "fixed"}], "tie": []}), sides));
        case["stage"] = json!([{"name": "gravity", "duration": 8.0, "local_damping": 0.8}]);
        let mut p = prepare(&case).unwrap();
        p.sim.damping = p.stages[0].damping;
        let origin = p.sim.energy().balance();
        let mut steps = 0;
        while steps < 100 || (p.sim.unbalanced_ratio() > 1e-6 && steps < p.stages[0].steps) {
            p.sim.step().unwrap();
            steps += 1;
        }
        let en = p.sim.energy();
        let e = &p.sim.model.elements;
        let uz = (0..e.len()).map(|i| e.displacement(i)[1].abs()).fold(0.0, f64::max);
        let side = ["left", "right"].iter().flat_map(|g| p.sim.model.groups.get(g).unwrap().to_vec()).collect::<Vec<_>>();
        let bulge = side.iter().map(|&i| e.displacement(i as usize)[0].abs()).fold(0.0, f64::max) / uz;
        (bulge, en.balance() - origin, en.boundary_work)
    }

    fn with_keys(mut a: Value, b: Value) -> Value {
        if let (Value::Object(a), Value::Object(b)) = (&mut a, b) {
            a.extend(b);
        }
        a
    }

    #[test]
    fn under_gravity_free_field_sides_confine_the_section_laterally() {
        // The columns settle with the model and their σ_xx = K0 σ_zz holds the sides in as tied
        // sides do (measured 5.0 % against 3.8 %: the one-sided stars of the side elements);
        // free sides bulge out (37 %).
        let (free, _, _) = side_bulge(json!({}));
        let (tied, tied_drift, _) = side_bulge(json!({"tie": [{"a": "left", "b": "right"}]}));
        let (confined, drift, work) = side_bulge(json!({"free_field": [{"group": "left", "normal": "-x"}, {"group": "right", "normal": "+x"}]}));
        assert!(confined < 1.5 * tied && free > 0.3, "side |u_x| / max |u_z|: free-field {confined:.3e}, tied {tied:.3e}, free sides {free:.3e}");
        // The columns' work on the sides is in the books: the balance moves as much as with tied
        // sides (the kick-wise work of gravity: −140 J against −142 J; the columns did 8.7 kJ).
        assert!(work > 0.0 && (drift - tied_drift).abs() < 1e-3 * work, "balance change {drift:.4e} J (tied sides {tied_drift:.4e} J), boundary work {work:.4e} J");
    }
}
