//! CPU cost of the attenuation-plane fit (paper section 4): what a renderer pays each time the
//! eye height or a material parameter changes. `cargo bench -p glossy-optics`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use glossy_optics::{fit_error, fit_planes, FitDomain, OpticsParams, PlaneOrientation};
use std::hint::black_box;

fn fit(c: &mut Criterion) {
    let params = OpticsParams::default();
    let domain = FitDomain::default();
    let mut group = c.benchmark_group("fit_planes");
    for count in [16u32, 64, 128, 256] {
        for orientation in [PlaneOrientation::Tilted, PlaneOrientation::Parallel] {
            let id = BenchmarkId::new(format!("{orientation:?}").to_lowercase(), count);
            group.bench_with_input(id, &count, |b, &count| {
                b.iter(|| fit_planes(black_box(&params), count, &domain, orientation))
            });
        }
    }
    group.finish();

    // A walking viewer whose eye height bobs refits every frame: the fit over a range of eye
    // heights, as a renderer without a cache would see it.
    c.bench_function("fit_planes/128 tilted, eye height varying", |b| {
        let mut frame = 0u32;
        b.iter(|| {
            frame = frame.wrapping_add(1);
            let p = OpticsParams {
                eye_height_m: 1.5 + 0.3 * (f64::from(frame % 64) / 64.0),
                ..params
            };
            fit_planes(&p, 128, &domain, PlaneOrientation::Tilted)
        })
    });

    let fitted = fit_planes(&params, 128, &domain, PlaneOrientation::Tilted);
    if let Ok(fitted) = fitted {
        c.bench_function("fit_error/128 tilted", |b| {
            b.iter(|| fit_error(black_box(&fitted)))
        });
    }
}

criterion_group!(benches, fit);
criterion_main!(benches);
