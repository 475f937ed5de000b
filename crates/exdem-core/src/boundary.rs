//! Prescribed motion of element groups: fixed, prescribed velocity or prescribed acceleration,
//! each as a function of time.

use crate::error::{Error, Result};

/// A scalar function of time.
#[derive(Clone, Debug, PartialEq)]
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

#[derive(Clone, Debug, PartialEq)]
pub enum Prescription {
    Fixed,
    Velocity(TimeFunction),
    Acceleration(TimeFunction),
}

/// One prescription on some degrees of freedom (`model::dof` bits) of a set of elements.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryCondition {
    pub group: String,
    pub elements: Vec<u32>,
    pub dofs: u8,
    pub prescription: Prescription,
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
}
