//! Dickmanns model benches: state + adjoint right-hand side, analytic (f_x^T lambda from the
//! analytic f_x) against num-dual (f64 f plus the num-dual gradient of H = lambda . f), in one
//! run; general path (winds, rotation, J2, oblateness, thrust) and the aligned path.

use criterion::{Criterion, criterion_group, criterion_main};
use hsv_dynamics::dickmanns::{Control, Dickmanns, NU, NX, State};
use nalgebra::{Const, SVector};
use num_dual::DualVec;
use std::hint::black_box;

type Dx = DualVec<f64, Const<NX>>;

fn point() -> (State, Control, State) {
    (
        State::from([
            22_000.0,
            0.6,
            20_902_900.0 + 230_000.0,
            -250.0,
            0.4,
            6000.0,
            0.2,
        ]),
        Control::from([0.45, 0.3, 0.1, 0.05, 20.0]),
        State::from([1e-3, 0.2, -1e-6, 2e-3, 0.5, -1e-4, 0.0]),
    )
}

fn dual_state_adjoint(m: &Dickmanns, x: &State, u: &Control, l: &State) -> (State, State) {
    let f = m.rhs(x, u);
    let lam: [f64; NX] = (*l).into();
    let us: [f64; NU] = (*u).into();
    let (_, g) = num_dual::gradient(
        |z: SVector<Dx, NX>| {
            let xs: [Dx; NX] = z.into();
            let uu: [Dx; NU] = std::array::from_fn(|i| Dx::from(us[i]));
            m.hamiltonian_generic(&xs, &uu, &lam)
        },
        x,
    );
    (f, -g)
}

fn bench(c: &mut Criterion) {
    let (x, u, l) = point();
    let general = Dickmanns::example_vehicle();
    let mut aligned = general.clone();
    aligned.wind = None;
    aligned.switches.rotation = false;
    aligned.switches.aligned = true;
    for (name, m) in [("general", &general), ("aligned", &aligned)] {
        let mut g = c.benchmark_group(format!("dickmanns_{name}"));
        g.bench_function("state_adjoint_analytic", |b| {
            b.iter(|| m.state_adjoint_rhs(black_box(&x), black_box(&u), black_box(&l)))
        });
        g.bench_function("state_adjoint_num_dual", |b| {
            b.iter(|| dual_state_adjoint(m, black_box(&x), black_box(&u), black_box(&l)))
        });
        g.bench_function("f_only", |b| b.iter(|| m.rhs(black_box(&x), black_box(&u))));
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
