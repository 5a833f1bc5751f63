//! criterion benches of the standard workloads (`omniwarp bench` runs the same from the CLI):
//! LUT generation (invpol, exact), remap (bilinear, bicubic; gray8, rgba8), fused undistortion
//! and unprojection at 1920x1080 and 3840x2160, on every backend this machine has (the GPU
//! adapter, the native CPU path). Times are end to end per call (upload, compute, readback on
//! the GPU). `cargo bench --bench kernels`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use omniwarp::gpu::{GpuContext, GpuOptions};
use omniwarp::image::{Interp, SampleOptions};
use omniwarp::{Backend, ImageBuf, OcamModel, PixelFormat, Projection, View, SO3};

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

fn bench(c: &mut Criterion) {
    let ctx = GpuContext::new(&GpuOptions::default()).ok();
    let mut backends = vec![("native", Backend::Native)];
    if let Some(ctx) = &ctx {
        backends.push(("gpu", Backend::Gpu(ctx)));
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
            for projection in [Projection::Invpol, Projection::Exact] {
                g.bench_function(
                    BenchmarkId::new(format!("lut {projection:?}"), name),
                    |bn| bn.iter(|| b.lut(&m, &view, projection).expect("lut")),
                );
            }
            for (fmt, src) in [("gray8", &gray), ("rgba8", &rgba)] {
                for interp in [Interp::Bilinear, Interp::Bicubic] {
                    let opts = SampleOptions {
                        interp,
                        ..Default::default()
                    };
                    g.bench_function(
                        BenchmarkId::new(format!("remap {fmt} {interp:?}"), name),
                        |bn| bn.iter(|| b.remap(src, &lut, &opts, None).expect("remap")),
                    );
                }
            }
            g.bench_function(BenchmarkId::new("undistort rgba8 bilinear", name), |bn| {
                bn.iter(|| {
                    b.undistort(
                        &m,
                        &view,
                        Projection::Invpol,
                        &rgba,
                        &SampleOptions::default(),
                    )
                    .expect("undistort")
                })
            });
            if let Backend::Gpu(ctx) = b {
                g.bench_function(BenchmarkId::new("unproject", name), |bn| {
                    bn.iter(|| {
                        omniwarp::gpu::kernels::unproject_map(ctx, &m, &SO3::identity())
                            .expect("rays")
                    })
                });
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
