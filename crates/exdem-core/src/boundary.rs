//! Prescribed motion of element groups: fixed, prescribed velocity or prescribed acceleration,
//! each as a function of time.

use crate::error::{Error, Result};

/// A scalar function of time.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum TimeFunction {
    Constant(f64),
    /// Piecewise linear through (time, value); held constant outside the table.
    Table { time: Vec<f64>, value: Vec<f64> },
    /// amplitude · sin(2π f t + phase).
    Sine { amplitude: f64, frequency: f64, phase: f64 },
}

impl TimeFunction {
    pub fn validate(&self, at: &str) -> Result<()> {
        match self {
            TimeFunction::Constant(v) if !v.is_finite() => Err(Error::input(at, v, "must be finite")),
            TimeFunction::Table { time, value } => {
                if time.is_empty() || time.len() != value.len() {
                    return Err(Error::input(
                        format!("{at}.time"),
                        format!("{} times, {} values", time.len(), value.len()),
                        "a table needs as many values as times, at least one",
                    ));
                }
                if let Some(k) = time.windows(2).position(|w| !(w[1] > w[0])) {
                    return Err(Error::input(format!("{at}.time[{}]", k + 1), time[k + 1], "times must increase strictly"));
                }
                if let Some(k) = value.iter().chain(time).position(|v| !v.is_finite()) {
                    return Err(Error::input(at, format!("entry {k}"), "table entries must be finite"));
                }
                Ok(())
            }
            TimeFunction::Sine { amplitude, frequency, phase } => {
                if !(amplitude.is_finite() && frequency.is_finite() && phase.is_finite()) || *frequency < 0.0 {
                    return Err(Error::input(at, format!("sine({amplitude}, {frequency}, {phase})"), "amplitude and phase must be finite, frequency ≥ 0"));
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    pub fn at(&self, t: f64) -> f64 {
        match self {
            TimeFunction::Constant(v) => *v,
            TimeFunction::Table { time, value } => {
                let k = time.partition_point(|&x| x <= t);
                if k == 0 {
                    value[0]
                } else if k == time.len() {
                    value[k - 1]
                } else {
                    let s = (t - time[k - 1]) / (time[k] - time[k - 1]);
                    value[k - 1] + s * (value[k] - value[k - 1])
                }
            }
            TimeFunction::Sine { amplitude, frequency, phase } => amplitude * (2.0 * std::f64::consts::PI * frequency * t + phase).sin(),
        }
    }
}

/// An applied force on a group: `force` (N, the total over the group in the model depth) times
/// f(t), shared among the group's elements in proportion to their tributary areas. It acts on
/// free dofs only (a prescribed dof's reaction takes it) and its work is booked as input.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Load {
    pub group: String,
    pub elements: Vec<u32>,
    pub share: Vec<f64>,
    pub force: [f64; 2],
    pub function: TimeFunction,
}

impl Load {
    /// The load on `elements` of `model`; `at` names it in messages.
    pub fn new(model: &crate::model::Model, at: &str, group: &str, elements: Vec<u32>, force: [f64; 2], function: TimeFunction) -> Result<Load> {
        if elements.is_empty() {
            return Err(Error::input(format!("{at}.group"), group, "the group has no elements to load"));
        }
        if !(force[0].is_finite() && force[1].is_finite()) {
            return Err(Error::input(format!("{at}.force"), format!("{force:?}"), "must be finite (N)"));
        }
        function.validate(at)?;
        let area: Vec<f64> = elements.iter().map(|&i| model.elements.area[i as usize]).collect();
        let total: f64 = area.iter().sum();
        let share = if total > 0.0 { area.iter().map(|a| a / total).collect() } else { vec![1.0 / elements.len() as f64; elements.len()] };
        Ok(Load { group: group.into(), elements, share, force, function })
    }
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Prescription {
    Fixed,
    Velocity(TimeFunction),
    Acceleration(TimeFunction),
}

impl Prescription {
    /// What the prescription does over a half step `h` ending at `t`: sets the velocity
    /// (`true`, velocity at `t`) or adds `h` × an acceleration (`false`, acceleration at the middle).
    pub fn over_half_step(&self, t: f64, h: f64) -> (bool, f64) {
        match self {
            Prescription::Fixed => (true, 0.0),
            Prescription::Velocity(f) => (true, f.at(t)),
            Prescription::Acceleration(f) => (false, f.at(t - 0.5 * h)),
        }
    }
}

/// The velocity after a half step `h` from `old` under a prescription's [`Prescription::over_half_step`].
pub fn prescribed_velocity(old: f64, h: f64, (is_velocity, value): (bool, f64)) -> f64 {
    if is_velocity {
        value
    } else {
        old + h * value
    }
}

/// One prescription on some degrees of freedom (`model::dof` bits) of a set of elements.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoundaryCondition {
    pub group: String,
    pub elements: Vec<u32>,
    pub dofs: u8,
    pub prescription: Prescription,
}

/// A Lysmer–Kuhlemeyer absorbing boundary on an edge of the model whose outward normal lies along
/// x or z: viscous dashpots ρV_p (normal) and ρV_s (tangential) per unit length and depth, driven by
/// a free-field velocity so that the incident wave enters while the outgoing one leaves:
/// F = c (v_ff − v) per dof, with v_ff the outcrop velocity (twice the incident wave's).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AbsorbingBoundary {
    pub group: String,
    pub elements: Vec<u32>,
    /// Dashpot coefficient (N s/m) of each element for x and z.
    pub dashpot: Vec<[f64; 2]>,
    /// Free-field (outcrop) velocity along x and z; `None`: a quiet boundary.
    pub input: [Option<TimeFunction>; 2],
    /// Axis of the edge's outward normal (0 = x, 1 = z).
    pub normal_axis: usize,
    /// The material of the half-space beyond the edge (its impedance ρV); `None`: each edge
    /// element's own.
    pub half_space: Option<u32>,
}

/// Each point's share of a line through the sorted positions `s`: half the distance to its
/// neighbours, the end points reaching out by `reach` (lower end, upper end).
pub fn shares(s: &[f64], reach: [f64; 2]) -> Vec<f64> {
    let n = s.len();
    (0..n)
        .map(|k| {
            let lo = if k == 0 { s[0] - reach[0] } else { 0.5 * (s[k - 1] + s[k]) };
            let hi = if k + 1 == n { s[k] + reach[1] } else { 0.5 * (s[k] + s[k + 1]) };
            hi - lo
        })
        .collect()
}

/// The elements of an edge sorted along it (axis `along`) and each one's share of the edge's
/// length: half the distance to its neighbours, the end elements reaching out by their radius.
pub fn edge_shares(model: &crate::model::Model, elements: &[u32], along: usize) -> (Vec<u32>, Vec<f64>) {
    let e = &model.elements;
    let mut order = elements.to_vec();
    order.sort_by(|&a, &b| e.reference[a as usize][along].total_cmp(&e.reference[b as usize][along]));
    let s: Vec<f64> = order.iter().map(|&i| e.reference[i as usize][along]).collect();
    let reach = [e.radius[order[0] as usize], e.radius[order[order.len() - 1] as usize]];
    let lengths = shares(&s, reach);
    (order, lengths)
}

/// Lysmer–Kuhlemeyer dashpots (N s/m along x and z) of elements with edge shares `length` (m) on an
/// edge with outward normal along `normal_axis`: ρV_p L l normal to the edge, ρV_s L l along it.
pub fn lysmer_dashpots(model: &crate::model::Model, elements: &[u32], length: &[f64], normal_axis: usize, half_space: Option<u32>) -> Vec<[f64; 2]> {
    elements
        .iter()
        .zip(length)
        .map(|(&i, &l)| {
            let m = half_space.map_or_else(|| model.material_of(i as usize), |k| &model.materials[k as usize]);
            let (vp, vs) = (m.p_wave_speed(model.plane), (m.shear_modulus() / m.density).sqrt());
            let mut c = [0.0; 2];
            c[normal_axis] = m.density * vp * l * model.depth;
            c[1 - normal_axis] = m.density * vs * l * model.depth;
            c
        })
        .collect()
}

impl AbsorbingBoundary {
    /// Dashpots for `elements` on an edge with outward normal along `normal_axis` (0 = x, 1 = z):
    /// each element's share of the edge ([`edge_shares`]) times the model depth.
    pub fn lysmer(model: &crate::model::Model, group: &str, elements: Vec<u32>, normal_axis: usize, input: [Option<TimeFunction>; 2]) -> Result<AbsorbingBoundary> {
        Self::lysmer_on(model, group, elements, normal_axis, input, None)
    }

    /// [`Self::lysmer`] with the impedance of the material `half_space` beyond the edge.
    pub fn lysmer_on(model: &crate::model::Model, group: &str, elements: Vec<u32>, normal_axis: usize, input: [Option<TimeFunction>; 2], half_space: Option<u32>) -> Result<AbsorbingBoundary> {
        if elements.is_empty() {
            return Err(Error::input(format!("absorbing[{group}].group"), group, "the group is empty"));
        }
        let (order, length) = edge_shares(model, &elements, 1 - normal_axis);
        let dashpot = lysmer_dashpots(model, &order, &length, normal_axis, half_space);
        for (d, f) in input.iter().enumerate() {
            if let Some(f) = f {
                f.validate(&format!("absorbing[{group}].input[{d}]"))?;
            }
        }
        Ok(AbsorbingBoundary { group: group.to_string(), elements: order, dashpot, input, normal_axis, half_space })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_holds_ends() {
        let f = TimeFunction::Table { time: vec![0.0, 1.0, 3.0], value: vec![0.0, 2.0, -2.0] };
        assert_eq!(f.at(-1.0), 0.0);
        assert_eq!(f.at(0.5), 1.0);
        assert_eq!(f.at(2.0), 0.0);
        assert_eq!(f.at(9.0), -2.0);
        assert!(TimeFunction::Table { time: vec![0.0, 0.0], value: vec![1.0, 1.0] }.validate("bc").is_err());
    }

    #[test]
    fn lysmer_dashpots_are_impedance_times_tributary_length() {
        let mut m = crate::model::Model::new(vec![crate::material::test_material()]);
        for k in 0..4 {
            m.elements.push([0.1 * k as f64, 0.0], 0.05, 0.01, 0, 0, 2000.0, 1.0);
        }
        let b = AbsorbingBoundary::lysmer(&m, "base", vec![3, 1, 0, 2], 1, [None, None]).unwrap();
        let mat = crate::material::test_material();
        let vs = (mat.shear_modulus() / mat.density).sqrt();
        let vp = mat.p_wave_speed(crate::material::Plane::Strain);
        // Sorted along x; end elements reach out by their radius: lengths 0.1, 0.1, 0.1, 0.1.
        assert_eq!(b.elements, vec![0, 1, 2, 3]);
        for c in &b.dashpot {
            assert!((c[0] - 2000.0 * vs * 0.1).abs() < 1e-9 * c[0]);
            assert!((c[1] - 2000.0 * vp * 0.1).abs() < 1e-9 * c[1]);
        }
        // A half-space of another material: its impedance, not the edge elements' own.
        let rock = crate::material::Material { youngs_modulus: 8.0 * mat.youngs_modulus, density: 2.0 * mat.density, ..mat.clone() };
        m.materials.push(rock.clone());
        let on_rock = AbsorbingBoundary::lysmer_on(&m, "base", vec![3, 1, 0, 2], 1, [None, None], Some(1)).unwrap();
        let (vs_rock, vp_rock) = ((rock.shear_modulus() / rock.density).sqrt(), rock.p_wave_speed(crate::material::Plane::Strain));
        for c in &on_rock.dashpot {
            assert!((c[0] - rock.density * vs_rock * 0.1).abs() < 1e-9 * c[0]);
            assert!((c[1] - rock.density * vp_rock * 0.1).abs() < 1e-9 * c[1]);
        }
    }
}
