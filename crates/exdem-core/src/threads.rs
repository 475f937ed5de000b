//! Which threads run a model's steps. A step has about ten parallel regions (kick, drift, each
//! law's stages, the stability check). Entered from a thread outside a rayon pool, each region
//! hands its work to the pool and sleeps until it is done: two thread wake-ups per region, which
//! on a model of a few thousand elements cost as much as the work. So the whole loop of steps runs
//! inside a pool ([`run_sized`]), where the calling thread is one of the workers; and below
//! [`SERIAL_BELOW`] elements it runs on a pool of one thread, whose parallel regions are plain
//! loops. Results do not change: the laws' sums are chunked the same way whatever the thread count.

use std::sync::OnceLock;

use rayon::{ThreadPool, ThreadPoolBuilder};

/// Models with fewer elements (bar nodes included) step on one thread (docs/benchmarks.md,
/// "Small models": the measured crossover of one against two threads). The environment variable
/// `EXDEM_SERIAL_BELOW` (an element count; 0: never) replaces it, for benchmarks that time a
/// given thread count on a small model; a value that is not a whole number is ignored.
pub const SERIAL_BELOW: usize = 1_000;

fn serial_below() -> usize {
    static BELOW: OnceLock<usize> = OnceLock::new();
    *BELOW.get_or_init(|| std::env::var("EXDEM_SERIAL_BELOW").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(SERIAL_BELOW))
}

/// The one-thread pool (`serial`) or the pool of rayon's default count (RAYON_NUM_THREADS, else
/// the cores), built on first use.
fn pool(serial: bool) -> Option<&'static ThreadPool> {
    static SERIAL: OnceLock<Option<ThreadPool>> = OnceLock::new();
    static PARALLEL: OnceLock<Option<ThreadPool>> = OnceLock::new();
    let cell = if serial { &SERIAL } else { &PARALLEL };
    cell.get_or_init(|| {
        let builder = ThreadPoolBuilder::new().thread_name(move |i| format!("exdem-{}{i}", if serial { "serial-" } else { "" }));
        if serial { builder.num_threads(1) } else { builder }.build().ok()
    })
    .as_ref()
}

/// Run `work` (a loop of steps of a model of `elements` elements) inside exdem's pools: the
/// one-thread pool below [`SERIAL_BELOW`] elements, the pool of every thread above. A caller
/// already inside a rayon pool (a benchmark or a test that chose its threads) keeps that pool.
/// Should a pool fail to start, `work` runs where it was called.
pub fn run_sized<R: Send>(elements: usize, work: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        return work();
    }
    match pool(elements < serial_below()) {
        Some(pool) => pool.install(work),
        None => work(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_models_step_on_one_thread_and_large_ones_inside_a_pool_of_all() {
        assert_eq!(run_sized(10, rayon::current_num_threads), 1);
        assert!(run_sized(10, || rayon::current_thread_index().is_some()));
        assert!(run_sized(usize::MAX, || rayon::current_thread_index().is_some()));
        assert_eq!(run_sized(usize::MAX, rayon::current_num_threads), ThreadPoolBuilder::new().build().unwrap().current_num_threads());
        // Inside a pool the caller chose, its threads are kept.
        let chosen = ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        assert_eq!(chosen.install(|| run_sized(10, rayon::current_num_threads)), 3);
    }
}
