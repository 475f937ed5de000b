//! The verification suite: each case measures one quantity against a closed form and says by how
//! much it differs. `exdem verify` runs them; `cargo test` runs them too (tests at the bottom).

pub mod dem;
pub mod free_field;
pub mod seismic;
pub mod wave;
pub mod wave_speed;
pub mod members;
pub mod pore;
pub mod section;
pub mod rc;

use crate::error::Result;

/// The outcome of one verification case.
#[derive(Clone, Debug)]
pub struct CaseResult {
    pub id: &'static str,
    pub measures: String,
    pub reference: f64,
    pub source: String,
    pub measured: f64,
    /// |measured − reference| / |reference|, or the absolute error where `measures` says so.
    pub error: f64,
    pub tolerance: f64,
    pub passed: bool,
    /// Named data columns for the figure in docs/verification.md.
    pub series: Vec<(String, Vec<f64>)>,
}

pub struct Case {
    pub id: &'static str,
    pub run: fn() -> Result<CaseResult>,
}

/// Every registered case, in a stable order.
pub fn registry() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.extend(dem::cases());
    cases.extend(wave::cases());
    cases.extend(wave_speed::cases());
    cases.extend(seismic::cases());
    cases.extend(free_field::cases());
    cases.extend(pore::cases());
    cases.extend(members::cases());
    cases.extend(rc::cases());
    cases
}

pub(crate) fn result(id: &'static str, measures: &str, source: &str, reference: f64, measured: f64, error: f64, tolerance: f64, series: Vec<(String, Vec<f64>)>) -> CaseResult {
    CaseResult {
        id,
        measures: measures.into(),
        reference,
        source: source.into(),
        measured,
        error,
        tolerance,
        passed: error <= tolerance,
        series,
    }
}

pub(crate) fn relative(measured: f64, reference: f64) -> f64 {
    (measured - reference).abs() / reference.abs()
}

/// Run one registered case and fail with its numbers if it does not pass (for the cargo tests).
#[cfg(test)]
pub(crate) fn check(id: &str) {
    let case = registry().into_iter().find(|c| c.id == id).unwrap();
    let r = (case.run)().unwrap();
    assert!(r.passed, "{id}: measured {} vs reference {} (error {:.3e} > tolerance {:.1e})", r.measured, r.reference, r.error, r.tolerance);
}

#[cfg(test)]
mod tests {
    #[test]
    fn ids_are_unique_and_namespaced() {
        let ids: Vec<&str> = super::registry().iter().map(|c| c.id).collect();
        let mut sorted = ids.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), ids.len());
        assert!(ids.iter().all(|id| id.contains('.')));
    }
}
