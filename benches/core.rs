//! Criterion benchmarks of the core on realistic particle sets: a 2D dam
//! break (a 1:2 column against the left wall of a 4:4 tank, three wall layers)
//! and a 3D one, started hydrostatic and advanced a few hundred steps, so the
//! neighbour structure is that of a real run rather than of random points.
//!
//! Groups: the neighbour build (sort by cell, reorder, pair list), one force
//! pass (density rate + acceleration; throughput in neighbour-pair
//! interactions), and one full step (throughput in particles: particle-steps
//! per second). A step rebuilds the pair list only when the skin may be used
//! up; the bench prints how often that happened in its steps, and
//! criterion_summary.py adds the build at the rate of a developing dam break.
//! `cargo bench --bench core -- <filter>` runs a subset, e.g. `-- 2d/100000`;
//! setting `SPHFLOW_BENCH_CASE=2d/100000` as well skips setting up the other
//! cases (all four take about a minute), which also keeps a profile clean.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::SVector;
use sphflow::setting::Value;
use sphflow::{Config, Kind, Simulation};

const RHO0: f64 = 1000.0;
const G: f64 = 9.81;

/// A dam break in D dimensions with about `target` particles in all
/// (fluid and walls), settled for `settle_steps` steps.
fn dam_break<const D: usize>(target: usize, settle_steps: u64) -> Simulation<D> {
    // Walls are a large share in 3D: refine the spacing until the count is near the target.
    let mut dx = (2.0 / target as f64).powf(1.0 / D as f64);
    let (mut pos, mut kind, mut rho, mut mass) = dam_break_particles::<D>(dx);
    for _ in 0..4 {
        let ratio = pos.len() as f64 / target as f64;
        if (ratio - 1.0).abs() < 0.1 {
            break;
        }
        dx *= ratio.powf(1.0 / D as f64);
        (pos, kind, rho, mass) = dam_break_particles::<D>(dx);
    }
    let (length, height, tank_height, breadth, layers) = (4.0f64, 2.0f64, 4.0f64, 0.5f64, 3i64);
    let c0 = 10.0 * (2.0 * G * height).sqrt();
    let n = pos.len();
    let margin = (layers + 2) as f64 * dx;
    let mut lo = SVector::<f64, D>::repeat(-margin);
    let mut hi = SVector::<f64, D>::repeat(length + margin);
    lo[D - 1] = -margin;
    hi[D - 1] = tank_height + height;
    if D == 3 {
        hi[1] = breadth + margin;
    }
    let config = Config::new(dx, 1.5 * dx, c0, lo, hi);
    let mut sim = Simulation::new(config, pos, vec![SVector::zeros(); n], mass, rho, kind).expect("valid scene");
    sim.step(settle_steps).expect("stable");
    sim
}

type Particles<const D: usize> = (Vec<SVector<f64, D>>, Vec<Kind>, Vec<f64>, Vec<f64>);

/// Column a x 2a (x breadth a/2 in 3D) in a 4a x 4a tank with a = 1 m, three
/// wall layers, hydrostatic densities and cell masses.
fn dam_break_particles<const D: usize>(dx: f64) -> Particles<D> {
    let (width, height, length, tank_height, breadth) = (1.0f64, 2.0f64, 4.0f64, 4.0f64, 0.5f64);
    let layers = 3i64;
    let count = |l: f64| (l / dx).round() as i64;
    let (nx, nz, nl, nh) = (count(width), count(height), count(length), count(tank_height));
    let ny = if D == 3 { count(breadth) } else { 1 };
    let c0 = 10.0 * (2.0 * G * height).sqrt();
    let b = c0 * c0 * RHO0 / 7.0;
    let mut pos = Vec::new();
    let mut kind = Vec::new();
    let mut depth = Vec::new();
    let point = |i: i64, j: i64, k: i64| {
        let mut x = SVector::<f64, D>::zeros();
        x[0] = (i as f64 + 0.5) * dx;
        if D == 3 {
            x[1] = (j as f64 + 0.5) * dx;
        }
        x[D - 1] = (k as f64 + 0.5) * dx;
        x
    };
    let (y_lo, y_hi) = if D == 3 { (-layers, ny + layers) } else { (0, 1) };
    for j in y_lo..y_hi {
        for k in -layers..nh {
            for i in -layers..nl + layers {
                let inside_x = (0..nl).contains(&i);
                let inside_y = D == 2 || (0..ny).contains(&j);
                let is_wall = k < 0 || !inside_x || !inside_y;
                let is_fluid = !is_wall && i < nx && k < nz;
                if is_wall || is_fluid {
                    let x = point(i, j, k);
                    pos.push(x);
                    kind.push(if is_fluid { Kind::Fluid } else { Kind::Wall });
                    depth.push(if i < nx + layers { (height - x[D - 1]).max(0.0) } else { 0.0 });
                }
            }
        }
    }
    let rho: Vec<f64> = depth.iter().map(|d| RHO0 * (1.0 + RHO0 * G * d / b).powf(1.0 / 7.0)).collect();
    let mass: Vec<f64> = rho.iter().map(|r| r * dx.powi(D as i32)).collect();
    (pos, kind, rho, mass)
}

fn bench_case<const D: usize>(c: &mut Criterion, label: &str, target: usize, settle: u64) {
    if std::env::var("SPHFLOW_BENCH_CASE").is_ok_and(|case| case != format!("{label}/{target}")) {
        return;
    }
    let mut sim = dam_break::<D>(target, settle);
    let n = sim.len() as u64;
    let pairs = sim.interaction_count();
    eprintln!(
        "{label}/{target}: {n} particles, {pairs} neighbour-pair interactions per force pass ({:.1} per particle)",
        pairs as f64 / n as f64
    );
    let samples = if n > 500_000 { 10 } else { 20 };

    let mut group = c.benchmark_group(format!("{label}/neighbor_build"));
    group.sample_size(samples).throughput(Throughput::Elements(n));
    group.bench_function(BenchmarkId::from_parameter(target), |b| b.iter(|| sim.rebuild_neighbors()));
    group.finish();

    let mut group = c.benchmark_group(format!("{label}/force_pass"));
    group.sample_size(samples).throughput(Throughput::Elements(pairs));
    group.bench_function(BenchmarkId::from_parameter(target), |b| b.iter(|| sim.evaluate_forces()));
    group.finish();

    let before = sim.stats();
    let mut group = c.benchmark_group(format!("{label}/step"));
    group.sample_size(samples).throughput(Throughput::Elements(n));
    group.bench_function(BenchmarkId::from_parameter(target), |b| b.iter(|| sim.step(1).expect("stable")));
    group.finish();
    // How many of the measured steps rebuilt the pair list, for criterion_summary.py.
    let after = sim.stats();
    let (steps, builds) = (after.n_steps - before.n_steps, after.n_neighbor_builds - before.n_neighbor_builds);
    eprintln!("{label}/{target}: {builds} neighbour builds in the {steps} steps of the step bench");
    let record = format!("{{\"steps\": {steps}, \"neighbor_builds\": {builds}}}\n");
    let path = std::path::Path::new("target/criterion").join(format!("{label}_step_builds_{target}.json"));
    if let Err(err) = std::fs::create_dir_all("target/criterion").and_then(|_| std::fs::write(&path, record)) {
        eprintln!("cannot write {}: {err}", path.display());
    }
}

/// The cost of each wall model and pressure term: a step of the 2D dam break
/// (10 000 particles, through the start of the collapse) with the walls as
/// dynamic boundary particles and as mDBC, and with the Riemann pressure.
fn wall_models(c: &mut Criterion) {
    let variants = [("dbc", "dbc", "symmetric"), ("mdbc", "mdbc", "symmetric"), ("mdbc_riemann", "mdbc", "riemann")];
    for (label, wall_model, scheme) in variants {
        if std::env::var("SPHFLOW_BENCH_CASE").is_ok_and(|case| case != format!("walls/{label}")) {
            continue;
        }
        let dx = (2.0 / 10_000f64).sqrt();
        let (pos, kind, rho, mass) = dam_break_particles::<2>(dx);
        let n = pos.len();
        // The vector from each wall particle to the tank's inner box [0, 4] x [0, 4].
        let normals = pos
            .iter()
            .zip(&kind)
            .map(|(x, k)| if *k == Kind::Wall { x.map(|v| v.clamp(0.0, 4.0)) - x } else { SVector::zeros() })
            .collect();
        let margin = 5.0 * dx;
        let mut config =
            Config::new(dx, 1.5 * dx, 10.0 * (2.0 * G * 2.0f64).sqrt(), SVector::repeat(-margin), SVector::from([4.0 + margin, 6.0]));
        config.set("wall_model", &Value::Name(wall_model.into())).expect("a wall model");
        config.set("pressure_scheme", &Value::Name(scheme.into())).expect("a pressure scheme");
        let mut sim =
            Simulation::with_normals(config, pos, vec![SVector::zeros(); n], mass, rho, kind, Some(normals)).expect("valid scene");
        sim.step(200).expect("stable");
        let mut group = c.benchmark_group("walls/step");
        group.sample_size(20).throughput(Throughput::Elements(n as u64));
        group.bench_function(BenchmarkId::from_parameter(label), |b| b.iter(|| sim.step(1).expect("stable")));
        group.finish();
    }
}

fn benches(c: &mut Criterion) {
    wall_models(c);
    bench_case::<2>(c, "2d", 10_000, 200);
    bench_case::<2>(c, "2d", 100_000, 100);
    bench_case::<2>(c, "2d", 1_000_000, 20);
    bench_case::<3>(c, "3d", 100_000, 50);
}

criterion_group!(core, benches);
criterion_main!(core);
