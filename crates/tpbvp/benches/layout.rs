//! Data-layout choice: the sweep's RK4 step on slices (`hsv_tpbvp::integrate`,
//! what the solver uses) versus the same step on `nalgebra::SVector<f64, 4>`
//! (what a const-generic trait would allow), on the brachistochrone
//! right-hand side plus its running-cost quadrature, 1000 steps.
//!
//! Run: `cargo bench -p hsv-tpbvp --bench layout`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use hsv_tpbvp::integrate::{Rk4Work, rk4_step};
use nalgebra::SVector;

const G: f64 = 9.80665;

fn f_slice(_t: f64, y: &[f64], theta: f64, out: &mut [f64]) {
    let (s, c) = theta.sin_cos();
    out[0] = y[2] * s;
    out[1] = -y[2] * c;
    out[2] = G * c;
    out[3] = 1.0;
}

fn f_svec(_t: f64, y: &SVector<f64, 4>, theta: f64) -> SVector<f64, 4> {
    let (s, c) = theta.sin_cos();
    SVector::<f64, 4>::new(y[2] * s, -y[2] * c, G * c, 1.0)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("rk4_1000_steps");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    let h = 1.8 / 1000.0;
    g.bench_function("slices", |b| {
        let mut w = Rk4Work::new(4);
        let mut y = [0.0, 10.0, 0.0, 0.0];
        let mut y1 = [0.0; 4];
        let mut k1 = [0.0; 4];
        b.iter(|| {
            y = [0.0, 10.0, 0.0, 0.0];
            for k in 0..1000 {
                let t = k as f64 * h;
                let theta = 0.3 + 0.5 * t;
                let mut rhs =
                    |tt: f64, yy: &[f64], o: &mut [f64]| f_slice(tt, yy, 0.3 + 0.5 * tt, o);
                f_slice(t, &y, theta, &mut k1);
                rk4_step(&mut rhs, t, h, &y, &k1, &mut y1, &mut w);
                y = y1;
            }
            black_box(y[0])
        })
    });
    g.bench_function("nalgebra_svector", |b| {
        b.iter(|| {
            let mut y = SVector::<f64, 4>::new(0.0, 10.0, 0.0, 0.0);
            for k in 0..1000 {
                let t = k as f64 * h;
                let th = |tt: f64| 0.3 + 0.5 * tt;
                let k1 = f_svec(t, &y, th(t));
                let k2 = f_svec(t + 0.5 * h, &(y + k1 * (0.5 * h)), th(t + 0.5 * h));
                let k3 = f_svec(t + 0.5 * h, &(y + k2 * (0.5 * h)), th(t + 0.5 * h));
                let k4 = f_svec(t + h, &(y + k3 * h), th(t + h));
                y += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
            black_box(y[0])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
