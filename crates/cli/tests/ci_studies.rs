//! CI-sized forms of issue 8's proof item "a 200-sample open-loop study of leg 2 and a 20-point
//! Q_D sweep": the shipped leg 2 (legs 1 then 2, 20,000 ft/s) flown open loop under the shipped
//! study's dispersions for 200 samples, and a 20-point Q_D sweep of legs 1 and 2 with leg 2
//! shortened to 5000 ft/s (40 intervals). Real properties are asserted (every sample flies,
//! thread-count independence, a sample depends on its index only, the expected signs of the
//! sensitivities, convergence at every sweep point, the monotone propellant trade), never
//! timings; the timings are in docs/BENCHMARKS.md "Sweeps and CI-sized studies".

use std::path::PathBuf;

use hsv_cli::config::LegConfig;
use hsv_cli::study::config::StudyConfig;
use hsv_cli::study::sweep::{self, SweepConfig};
use hsv_cli::study::{Nominal, output, run_samples};

fn cases() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn corr(x: &[f64], y: &[f64]) -> f64 {
    let (mx, my) = (mean(x), mean(y));
    let cov: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let vy: f64 = y.iter().map(|b| (b - my) * (b - my)).sum();
    cov / (vx * vy).sqrt()
}

/// 200 open-loop samples of the shipped leg 2 (its nominal: leg 1 then leg 2 solved as
/// `hsv solve --leg 2 data/cases/leg2.toml`) under every dispersion of
/// `data/cases/leg2-study.toml` (CL, CD, Cm, CT, Isp, density, initial state and mass), mode
/// open loop only. Every sample flies to the cutoff; 1 and 2 worker threads give identical
/// records; samples 150..160 run alone equal the same samples of the full run; the
/// propellant rises with the CD error and falls with the Isp error (at the same control
/// history, more drag takes longer to reach the cutoff speed and a higher Isp burns less fuel
/// for the same thrust); the dispersions have zero mean, so the mean propellant is within 1 %
/// of the nominal's.
#[test]
fn open_loop_study_of_leg2_200_samples() {
    let leg = LegConfig::load(&cases().join("leg2.toml")).unwrap();
    let nom = Nominal::solve(leg).unwrap();
    assert!(nom.converged);
    let text = std::fs::read_to_string(cases().join("leg2-study.toml"))
        .unwrap()
        .replace(
            "mode = [\"open_loop\", \"closed_loop\"]",
            "mode = \"open_loop\"",
        );
    let cfg = StudyConfig::parse(&text, "leg2-study.toml").unwrap();
    assert_eq!(cfg.study.samples, 200);
    let two = run_samples(&nom, &cfg.study, 0..200, 2).unwrap();
    assert_eq!(two.len(), 200);
    let failed: Vec<_> = two.iter().filter(|r| r.outcome.is_err()).collect();
    assert!(failed.is_empty(), "{failed:?}");
    let one = run_samples(&nom, &cfg.study, 0..200, 1).unwrap();
    assert_eq!(one, two, "1 and 2 threads");
    let part = run_samples(&nom, &cfg.study, 150..160, 2).unwrap();
    assert_eq!(part[..], two[150..160]);

    let prop: Vec<f64> = two
        .iter()
        .map(|r| r.outcome.as_ref().unwrap().propellant_lb)
        .collect();
    // columns of SampleRecord::dispersion: 2 = CD relative, 7 = Isp relative
    let cd: Vec<f64> = two.iter().map(|r| r.dispersion[2]).collect();
    let isp: Vec<f64> = two.iter().map(|r| r.dispersion[7]).collect();
    let (c_cd, c_isp) = (corr(&cd, &prop), corr(&isp, &prop));
    let m = mean(&prop);
    let n = nom.outcome.propellant_lb;
    eprintln!(
        "200 samples: propellant mean {m:.1} lb (nominal {n:.1}), corr(CD, propellant) {c_cd:.3}, corr(Isp, propellant) {c_isp:.3}"
    );
    assert!(c_cd > 0.2, "corr(cd, propellant) = {c_cd}");
    assert!(c_isp < -0.2, "corr(isp, propellant) = {c_isp}");
    assert!((m - n).abs() < 0.01 * n, "mean {m} nominal {n}");
    let stats = output::summarize(&nom, &two, 5);
    assert_eq!((stats.samples, stats.failed), (200, 0));
    let p = stats.statistics["propellant_lb"];
    assert!(p.min <= p.p5 && p.p5 <= p.p50 && p.p50 <= p.p95 && p.p95 <= p.max);
}

/// A 20-point Q_D sweep, 650 to 1125 psf in 25 psf steps (1000 psf, the base, on the grid),
/// of legs 1 and 2 with leg 2 to 5000 ft/s on 40 intervals (the shipped solver settings and
/// tolerances otherwise): the start point's leg 1 is the plain solve, bit for bit; every point
/// converges with its largest Q within 5 psf of its Q_D and leg 1 ending at its own Q_D; a
/// higher Q_D flies lower in denser air, where the thrust T = Q CT is larger at the same
/// speed, so each leg's duration falls strictly with Q_D, leg 1's propellant falls strictly,
/// and legs 1 + 2 together use over 15 % less at 1125 than at 650 psf (measured 19 %). The
/// total is not asserted point by point: the short leg 2 alone is flat within +-40 lb above
/// 925 psf, and the start point (solved cold) sits 20 lb above its warm neighbour at 975 psf
/// (leg 1 has several local minima, docs/LEGS.md).
///
/// Not in this form: Q_D below 600 psf (leg 1 at 500 psf reaches its 2000-iteration limit
/// when warm-started from 579 psf) and above 1250 psf (leg 2's flown alpha reaches the aero
/// data's floor of -1 deg; see docs/ROBUSTNESS.md "Q_D trade").
#[test]
fn qd_sweep_20_points_short_leg2() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(cases().join("leg1.toml"), dir.path().join("leg1.toml")).unwrap();
    let leg2 = std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 5000.0")
        .replace("intervals = 400", "intervals = 40");
    std::fs::write(dir.path().join("leg2-short.toml"), &leg2).unwrap();
    let p = dir.path().join("sweep.toml");
    std::fs::write(
        &p,
        "[sweep]\nleg_config = \"leg2-short.toml\"\nthreads = 2\n[[sweep.parameter]]\nfield = \"target.q_target_psf\"\nlegs = [1, 2]\nfrom = 650.0\nto = 1125.0\npoints = 20\n",
    )
    .unwrap();
    let cfg = SweepConfig::load(&p).unwrap();
    assert_eq!(cfg.points.len(), 20);
    assert_eq!(cfg.start, 14, "the point at the base 1000 psf");
    let r = sweep::run(&cfg, 2, &|_, _| {}).unwrap();
    print!("{}", sweep::to_csv(&cfg, &r.points));
    let plain = hsv_cli::legs::solve_config(
        LegConfig::load(&dir.path().join("leg2-short.toml")).unwrap(),
        &mut (),
    )
    .unwrap();
    let prev = plain.previous.as_ref().unwrap();
    assert_eq!(
        r.points[14].legs[0].propellant_lb.to_bits(),
        prev.propellant_lb.to_bits()
    );
    for (pt, pc) in r.points.iter().zip(&cfg.points) {
        let q_d = pc.legs[1].target.q_target_psf;
        assert!(pt.converged, "{pt:?}");
        assert!(pt.q_max_psf < q_d + 5.0, "{pt:?}");
        let s = r.solutions[pt.index].as_ref().unwrap();
        // leg 2 starts at leg 1's end, where Q = Q_D within the leg-1 tolerance
        assert!((s.last.solution.constraints[0]).abs() < 0.1, "{pt:?}");
    }
    for w in r.points.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            b.legs[0].propellant_lb < a.legs[0].propellant_lb,
            "{a:?} {b:?}"
        );
        assert!(
            b.legs[0].final_time_s < a.legs[0].final_time_s,
            "{a:?} {b:?}"
        );
        assert!(
            b.legs[1].final_time_s < a.legs[1].final_time_s,
            "{a:?} {b:?}"
        );
    }
    let (first, last) = (r.points[0].propellant_lb, r.points[19].propellant_lb);
    assert!(last < 0.85 * first, "{first} -> {last}");
}
