//! One full time step of plain DEM contact on the shared peer benchmark problem
//! (../shared/peers): equal discs R = 0.01 m on a hexagonal lattice with a relative pre-overlap of
//! 1e-3, k_n = 1e6 N/m, k_s = 0.25 k_n, perimeter fixed, gravity, dt = 1e-5 s.
//! Threads: set RAYON_NUM_THREADS. Throughput is reported in elements (particle-steps/s).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use exdem_core::boundary::{BoundaryCondition, Prescription};
use exdem_core::laws::element_springs::{ElementSpringParams, ElementSprings};
use exdem_core::laws::Interaction;
use exdem_core::material::Material;
use exdem_core::model::{dof, Model};
use exdem_core::simulation::Simulation;

pub fn peer_problem(nx: usize, nz: usize) -> Simulation {
    let r = 0.01;
    let s = 2.0 * r * (1.0 - 1e-3);
    let material = Material {
        name: "peer".into(),
        youngs_modulus: 1e8,
        poisson_ratio: 0.25,
        density: 2000.0,
        friction_angle: 30.0,
        cohesion: 0.0,
        tensile_strength: 0.0,
        damping_ratio: 0.05,
    };
    let mut model = Model::new(vec![material]);
    let mut perimeter = Vec::new();
    for row in 0..nz {
        let offset = if row % 2 == 1 { 0.5 * s } else { 0.0 };
        for col in 0..nx {
            let i = model.elements.len() as u32;
            model.elements.push([col as f64 * s + offset, row as f64 * s * 3f64.sqrt() / 2.0], r, std::f64::consts::PI * r * r, 0, 0, 2000.0, 1.0);
            if row == 0 || col == 0 || row == nz - 1 || col == nx - 1 {
                perimeter.push(i);
            }
        }
    }
    let laws: Vec<Box<dyn Interaction>> =
        vec![Box::new(ElementSprings::new(&model, ElementSpringParams { normal_stiffness: Some(1e6), shear_ratio: 0.25, skin: 0.002 }))];
    let fixed = BoundaryCondition { group: "perimeter".into(), elements: perimeter, dofs: dof::X | dof::Z | dof::ROT, prescription: Prescription::Fixed };
    Simulation::new(model, laws, vec![fixed], [0.0, -9.81], 1e-5).expect("valid benchmark model")
}

fn bench(c: &mut Criterion) {
    let threads = rayon::current_num_threads();
    let mut group = c.benchmark_group(format!("dem_step/threads={threads}"));
    group.sample_size(10);
    for n in [100usize, 316] {
        let mut sim = peer_problem(n, n);
        sim.run(5).unwrap();
        group.throughput(Throughput::Elements((n * n) as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n * n), &n, |b, _| b.iter(|| sim.step().unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
