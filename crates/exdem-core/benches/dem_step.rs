//! One full time step (every law's forces, integration, list maintenance) of the shared bonded
//! benchmark of ../shared/peers, for each law `exdem bench` runs, at N = 10,000 and 99,856 and on
//! 1 and 2 threads: equal discs R = 0.01 m on a hexagonal lattice with a relative pre-overlap of
//! 1e-3, E = 1e8 Pa, ν = 0.25, ρ = 2000 kg/m³, perimeter fixed, gravity, dt = 1e-5 s.
//! The cases are those of python/exdem/bench.py (see its docstring for what each law computes),
//! built through the case reader as a run builds them. Throughput is reported in elements
//! (particle-steps/s).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use serde_json::{json, Value};

use exdem_core::case::CaseFile;
use exdem_core::simulation::Simulation;

const LAWS: [&str; 4] = ["element-springs", "pore-spring", "elastic-wave-paper", "elastic-wave-conservative"];

/// The case of `law` on an n × n lattice, as python/exdem/bench.py `build` writes it.
fn peer_case(law: &str, n: usize) -> Value {
    let r = 0.01;
    let s = 2.0 * r * (1.0 - 1e-3);
    let (mut x, mut z, mut perimeter) = (Vec::new(), Vec::new(), Vec::new());
    for row in 0..n {
        for col in 0..n {
            if row == 0 || col == 0 || row == n - 1 || col == n - 1 {
                perimeter.push(x.len());
            }
            x.push(col as f64 * s + (row % 2) as f64 * 0.5 * s);
            z.push(row as f64 * s * 3f64.sqrt() / 2.0);
        }
    }
    let springs = json!({"kn": 1e6, "shear_ratio": 0.25, "skin": 0.002});
    let laws = match law {
        "element-springs" => json!({"element_springs": springs}),
        "pore-spring" => {
            let mut skip = springs.clone();
            skip["linked_pairs"] = json!("skip");
            json!({"element_springs": skip, "pore_springs": {"breakage": "brittle"}})
        }
        "elastic-wave-paper" => json!({"elastic_wave": {"gradient": "paper", "force": "paper"}}),
        _ => json!({"elastic_wave": {"gradient": "cell", "force": "conservative"}}),
    };
    let mut case = json!({
        "title": format!("peer benchmark {law} {n} x {n}"),
        "model": {"tributary_area": "disc", "gravity": [0.0, -9.81], "plane": "stress"},
        "material": [{"name": "m", "E": 1e8, "nu": 0.25, "rho": 2000, "friction_angle": 30, "damping_ratio": 0.05}],
        "region": [{"name": "lattice", "material": "m", "packing": "explicit", "x": x, "z": z, "r": vec![r; n * n]}],
        "group": [{"name": "perimeter", "elements": perimeter}],
        "bc": [{"group": "perimeter", "kind": "fixed"}],
        "laws": laws,
        "time": {"dt": 1e-5},
        "stage": [{"name": "run", "steps": 1}],
    });
    if law != "element-springs" {
        case["links"] = json!({"gap_tolerance": 0.01});
    }
    if law == "pore-spring" {
        // Strengths out of reach: the breakage checks run and never fire.
        case["material"][0]["tensile_strength"] = json!(1e9);
        case["material"][0]["cohesion"] = json!(1e9);
    }
    if law.starts_with("elastic-wave") {
        let top = z.iter().cloned().fold(0.0, f64::max);
        let right = x.iter().cloned().fold(0.0, f64::max);
        case["model"]["tributary_area"] = json!("cell");
        case["region"][0]["rectangle"] = json!([-r, -r, right + r, top + r]);
    }
    case
}

fn peer_problem(law: &str, n: usize) -> Simulation {
    CaseFile::from_json(&peer_case(law, n).to_string()).and_then(|c| c.prepare()).expect("valid benchmark case").sim
}

fn bench(c: &mut Criterion) {
    for law in LAWS {
        let mut group = c.benchmark_group(format!("dem_step/{law}"));
        group.sample_size(10);
        for n in [100usize, 316] {
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                // Built on first use, so a filtered `cargo bench` builds only what it runs, and in
                // the pool it runs in, as a run on `threads` would build it.
                let mut sim: Option<Simulation> = None;
                group.throughput(Throughput::Elements((n * n) as u64));
                group.bench_function(BenchmarkId::new(format!("threads={threads}"), n * n), |b| {
                    let sim = sim.get_or_insert_with(|| {
                        pool.install(|| {
                            let mut sim = peer_problem(law, n);
                            sim.run(5).unwrap();
                            sim
                        })
                    });
                    b.iter(|| pool.install(|| sim.step().unwrap()))
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
