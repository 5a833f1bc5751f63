//! criterion benches of the standard workloads (`omniwarp bench` runs the same from the CLI):
//! LUT generation (invpol, exact), remap (bilinear, bicubic; gray8, rgba8), fused undistortion
//! and unprojection at 1920x1080 and 3840x2160, on every backend this machine has (the GPU
//! adapter, the native CPU path). `cargo bench --bench kernels`.
//!
//! Each workload is measured end to end per call (upload, compute, readback on the GPU) as
//! `WORKLOAD/BACKEND`, and on the GPU also as `WORKLOAD [gpu time]/gpu`: the compute passes
//! alone, by timestamp queries where the adapter has them (else submit-to-done).

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use omniwarp::gpu::{GpuContext, GpuOptions};
use omniwarp::image::{Interp, SampleOptions};
use omniwarp::{Engine, ImageBuf, OcamModel, PixelFormat, Projection, View, SO3};

fn model(w: u32, h: u32) -> OcamModel {
    let s = omniwarp::assets::sample_model();
    let m = s
        .scaled(h as f64 / s.height as f64, w, h)
        .expect("valid scale");
    OcamModel {
        yc: m.yc + (w as f64 - h as f64) / 2.0,
        ..m
    }
}

fn noise(w: u32, h: u32, format: PixelFormat) -> ImageBuf {
    let mut img = ImageBuf::new(w, h, format).expect("valid size");
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for b in img.data.iter_mut() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *b = (x >> 24) as u8;
    }
    img
}

/// One workload: a name and the call it times.
type Workload<'a> = (String, Box<dyn Fn() + 'a>);

fn bench(c: &mut Criterion) {
    let ctx = GpuContext::new(&GpuOptions::default())
        .ok()
        .map(std::sync::Arc::new);
    let mut backends = vec![("native", Engine::Native)];
    if let Some(ctx) = &ctx {
        backends.push(("gpu", Engine::Gpu(ctx.clone())));
    }
    for (w, h) in [(1920u32, 1080u32), (3840, 2160)] {
        let m = model(w, h);
        let view = View::perspective_sf(4.0, w, h).expect("valid view");
        let rgba = noise(w, h, PixelFormat::Rgba8);
        let gray = noise(w, h, PixelFormat::Gray8);
        let mut g = c.benchmark_group(format!("{w}x{h}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(u64::from(w) * u64::from(h)));
        for (name, b) in &backends {
            let lut = b.lut(&m, &view, Projection::Invpol).expect("lut");
            let (m, view, lut) = (&m, &view, &lut);
            let mut work: Vec<Workload<'_>> = vec![];
            for projection in [Projection::Invpol, Projection::Exact] {
                work.push((
                    format!("lut {projection:?}"),
                    Box::new(move || drop(b.lut(m, view, projection).expect("lut"))),
                ));
            }
            for (fmt, src) in [("gray8", &gray), ("rgba8", &rgba)] {
                for interp in [Interp::Bilinear, Interp::Bicubic] {
                    let opts = SampleOptions {
                        interp,
                        ..Default::default()
                    };
                    work.push((
                        format!("remap {fmt} {interp:?}"),
                        Box::new(move || drop(b.remap(src, lut, &opts, None).expect("remap"))),
                    ));
                }
            }
            let rgba = &rgba;
            work.push((
                "undistort rgba8 bilinear".into(),
                Box::new(move || {
                    let opts = SampleOptions::default();
                    let out = b.undistort(m, view, Projection::Invpol, rgba, &opts);
                    drop(out.expect("undistort"))
                }),
            ));
            if let Engine::Gpu(_) = b {
                work.push((
                    "unproject".into(),
                    Box::new(move || {
                        let rays = b.unproject(m, &SO3::identity());
                        drop(rays.expect("rays"))
                    }),
                ));
            }
            for (workload, f) in &work {
                g.bench_function(BenchmarkId::new(workload, name), |bn| bn.iter(f));
                if let Engine::Gpu(ctx) = b {
                    let id = BenchmarkId::new(format!("{workload} [gpu time]"), name);
                    g.bench_function(id, |bn| bn.iter_custom(|iters| gpu_time(ctx, iters, f)));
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
