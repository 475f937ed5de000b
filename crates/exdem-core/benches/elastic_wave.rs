//! Elastic-wave law: b/a (strain) stage + force stage on a 1e5-element hexagonal block, on 1 and
//! 2 threads, and the same with the failure check of a breakable continuum (strengths out of
//! reach, so that nothing breaks). Throughput is reported in elements per second
//! (= element-steps/s).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use exdem_core::laws::elastic_wave::{ElasticWave, ElasticWaveParams, Gradient};
use exdem_core::laws::{Breakage, Dofs, Interaction};
use exdem_core::material::Material;
use exdem_core::model::{Links, Model};
use exdem_core::packing::{lattice, tributary_areas, Lattice, Polygon};

fn hexagonal_block() -> Model {
    let r = 0.005;
    // 316 columns × 316 rows ≈ 1e5 elements.
    let domain = Polygon::rectangle(0.0, 0.0, 316.0 * 2.0 * r, 316.0 * 3f64.sqrt() * r);
    let discs = lattice(&domain, Lattice::Hexagonal, r).unwrap();
    let areas = tributary_areas(&domain, &discs);
    let m = Material {
        name: "rock".into(),
        youngs_modulus: 1e8,
        poisson_ratio: 0.3,
        density: 2000.0,
        friction_angle: 30.0,
        cohesion: 1e12,
        tensile_strength: 1e12,
        damping_ratio: 0.0,
        crushing: None,
    };
    let mut model = Model::new(vec![m]);
    for (d, a) in discs.iter().zip(areas) {
        model.elements.push([d.x, d.z], d.r, a, 0, 0, 2000.0, 1.0);
    }
    model.links = Links::build(&model.elements, 0.01);
    for (i, p) in model.elements.position.iter_mut().enumerate() {
        p[0] += 1e-6 * ((i * 7919) % 101) as f64 / 101.0;
    }
    model
}

fn bench(c: &mut Criterion) {
    let model = hexagonal_block();
    let n = model.elements.len();
    let mut group = c.benchmark_group("elastic_wave");
    group.throughput(Throughput::Elements(n as u64));
    group.sample_size(20);
    let variants = [
        ("cell/corotational", Gradient::Cell, true, Breakage::None),
        ("cell/small_strain", Gradient::Cell, false, Breakage::None),
        ("corrected/corotational", Gradient::Corrected, true, Breakage::None),
        ("cell/corotational/failure_check", Gradient::Cell, true, Breakage::Brittle),
    ];
    let mut failures = Vec::new();
    for (name, gradient, corotational, breakage) in variants {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut law = ElasticWave::new(&model, ElasticWaveParams { gradient, corotational, breakage, ..Default::default() });
            let mut f = Dofs::zeros(n);
            group.bench_function(format!("{name}/{threads}_threads/{n}_elements"), |b| {
                b.iter(|| {
                    pool.install(|| {
                        law.add_forces(&model, 0.0, &mut f);
                        law.failed_links(&model, &mut failures);
                    })
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
