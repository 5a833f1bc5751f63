//! criterion benches of the standard workloads ([`omniwarp::workloads`], which `omniwarp bench`
//! runs from the CLI): unprojection, LUT generation (invpol, exact), remap (bilinear, bicubic;
//! gray8, rgba8) and fused undistortion at 1920x1080 and 3840x2160, on every backend this
//! machine has (the GPU adapter, the native CPU path). `cargo bench --bench kernels`.
//!
//! Each workload is measured end to end per call (upload, compute, readback on the GPU) as
//! `WORKLOAD VARIANT/BACKEND` (the names `omniwarp bench` prints), and on the GPU also as
//! `WORKLOAD VARIANT [gpu time]/gpu`: the compute passes alone, by timestamp queries where
//! the adapter has them (else submit-to-done).

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use omniwarp::gpu::GpuContext;
use omniwarp::workloads::Workloads;
use omniwarp::Engine;

fn bench(c: &mut Criterion) {
    let mut backends = vec![("native", Engine::Native)];
    if let Ok(gpu) = Engine::gpu() {
        backends.push(("gpu", gpu));
    }
    for (w, h) in [(1920u32, 1080u32), (3840, 2160)] {
        let mut g = c.benchmark_group(format!("{w}x{h}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(u64::from(w) * u64::from(h)));
        for (name, b) in &backends {
            let data = Workloads::new(b, w, h).expect("the standard workloads");
            for work in data.list(b) {
                let workload = format!("{} {}", work.name, work.variant);
                let f = || (work.run)().expect(&workload);
                g.bench_function(BenchmarkId::new(&workload, name), |bn| bn.iter(f));
                if let Some(ctx) = b.gpu_context() {
                    let id = BenchmarkId::new(format!("{workload} [gpu time]"), name);
                    g.bench_function(id, |bn| bn.iter_custom(|iters| gpu_time(ctx, iters, &f)));
                }
            }
        }
        g.finish();
    }
}

/// The summed GPU time of the compute passes of `iters` calls of `f`.
fn gpu_time(ctx: &GpuContext, iters: u64, f: &dyn Fn()) -> Duration {
    (0..iters)
        .map(|_| {
            ctx.start_gpu_timing();
            f();
            let t = ctx.take_gpu_time().expect("GPU timer");
            t.expect("a GPU time for each call").total
        })
        .sum()
}

criterion_group!(benches, bench);
criterion_main!(benches);
