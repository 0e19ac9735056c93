//! Wall time of the dpm benchmark (UDDS, 61 x 21) through the generic solver, per boundary method.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use dp_solver::BoundaryMethod;
use hevdp::dpm_bench::{self, BenchConfig, DpmHev};

fn bench(c: &mut Criterion) {
    let cycle = dpm_bench::load_cycle("udds").expect("built-in cycle");
    let vehicle = DpmHev::new(
        dpm_bench::stage_demands(&cycle.time_s, &cycle.speed_mps).expect("valid cycle"),
    );
    let mut group = c.benchmark_group("dpm_udds_61x21");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(5));
    for (name, boundary) in [
        ("line", BoundaryMethod::Line),
        ("none", BoundaryMethod::None),
        ("levelset", BoundaryMethod::LevelSet),
    ] {
        let config = BenchConfig {
            boundary,
            ..BenchConfig::default()
        };
        let problem = dpm_bench::problem(&vehicle, &config).expect("valid problem");
        group.bench_function(name, |b| {
            b.iter(|| black_box(problem.solve(&vehicle).expect("feasible").cost))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
