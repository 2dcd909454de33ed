use super::*;
use crate::units::*;

const REF_SI: &str = include_str!("../../../../data/us76/us76_reference_si.csv");
const REF_US: &str = include_str!("../../../../data/us76/us76_reference_us.csv");

struct Row {
    z: f64,
    t: f64,
    p: f64,
    rho: f64,
    a: f64,
    drho: f64,
    da: f64,
}

fn rows(text: &str) -> Vec<Row> {
    let mut out = Vec::new();
    let mut header = true;
    for line in text.lines() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        if header {
            header = false;
            continue;
        }
        let f: Vec<f64> = line
            .split(',')
            .take(12)
            .map(|s| s.parse().unwrap())
            .collect();
        out.push(Row {
            z: f[0],
            t: f[2],
            p: f[4],
            rho: f[5],
            a: f[6],
            drho: f[10],
            da: f[11],
        });
    }
    out
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Worst relative errors of (T, p, rho, a) vs the SI reference, below and above 86 km.
fn worst_vs_reference(atm: &Atmosphere, zmax_m: f64) -> ([f64; 4], [f64; 4]) {
    let mut lo = [0.0f64; 4];
    let mut hi = [0.0f64; 4];
    for r in rows(REF_SI) {
        if r.z > zmax_m {
            continue;
        }
        let s = atm.eval(m_to_ft(r.z));
        let e = [
            rel(r_to_k(s.temperature_r), r.t),
            rel(psf_to_pa(s.pressure_psf), r.p),
            rel(slug_ft3_to_kg_m3(s.density_slug_ft3), r.rho),
            rel(ft_to_m(s.speed_of_sound_ft_s), r.a),
        ];
        let w = if r.z <= 86_000.0 { &mut lo } else { &mut hi };
        for i in 0..4 {
            w[i] = w[i].max(e[i]);
        }
    }
    (lo, hi)
}

#[test]
fn us76_matches_reference_values() {
    let atm = Atmosphere::new(AtmosphereKind::Us76);
    let (lo, hi) = worst_vs_reference(&atm, 1.0e6);
    eprintln!("us76 worst rel err (T,p,rho,a) <=86 km {lo:?}  >86 km {hi:?}");
    for e in lo {
        assert!(e < 1e-5, "below 86 km: {lo:?}");
    }
    for e in hi {
        assert!(e < 1e-3, "above 86 km: {hi:?}");
    }
}

#[test]
fn us76_derivatives_match_reference() {
    // Below 86 km the reference derivatives are analytic, one-sided at the layer boundaries
    // (from the layer above; from below at 86 km): we evaluate 1 mm to that side. Above 86 km
    // they are central differences (+-1 km below 150 km, +-5 km above) of the reference's own
    // values, accurate to about 0.5 %; at 100 and 110 km those differences straddle a switch of
    // the Standard's formulas (N2 mixing ends at 100 km, the T profile changes at 110 km) and
    // are not derivatives of either side, so those two rows are left out.
    let atm = Us76::new();
    let mut lo = 0.0f64;
    let mut hi = 0.0f64;
    for r in rows(REF_SI) {
        if r.z == 100_000.0 || r.z == 110_000.0 {
            continue;
        }
        let z = if r.z < 86_000.0 {
            r.z + 1e-3
        } else {
            r.z - 1e-3
        };
        let s = atm.eval(m_to_ft(z));
        let drho = s.drho_dh * KG_M3_PER_SLUG_FT3 / M_PER_FT;
        let e1 = rel(drho, r.drho);
        let e2 = (s.da_dh - r.da).abs() / r.da.abs().max(1e-3);
        if r.z <= 86_000.0 {
            lo = lo.max(e1).max(e2);
        } else {
            hi = hi.max(e1).max(e2);
        }
    }
    eprintln!("us76 derivative worst rel err <=86 km {lo:.3e}  >86 km {hi:.3e}");
    assert!(lo < 1e-5, "{lo}");
    assert!(hi < 1e-2, "{hi}");
}

#[test]
fn us_reference_file_consistent_with_conversions() {
    let atm = Us76::new();
    let mut worst = 0.0f64;
    for r in rows(REF_US) {
        if r.z > m_to_ft(86_000.0) {
            continue;
        }
        let s = atm.eval(r.z);
        worst = worst
            .max(rel(s.temperature_r, r.t))
            .max(rel(s.pressure_psf, r.p))
            .max(rel(s.density_slug_ft3, r.rho))
            .max(rel(s.speed_of_sound_ft_s, r.a));
    }
    eprintln!("us76 vs US-customary reference below 86 km: {worst:.3e}");
    assert!(worst < 1e-5);
}

#[test]
fn us76_analytic_derivatives_match_finite_differences() {
    let atm = Us76::new();
    let mut worst = 0.0f64;
    let mut z = 500.0;
    while z < 999_000.0 {
        let h = m_to_ft(z);
        let d = 0.5; // ft
        let (sp, sm, s0) = (atm.eval(h + d), atm.eval(h - d), atm.eval(h));
        let fd1 = (sp.density_slug_ft3 - sm.density_slug_ft3) / (2.0 * d);
        let fd2 = (sp.drho_dh - sm.drho_dh) / (2.0 * d);
        let fda = (sp.speed_of_sound_ft_s - sm.speed_of_sound_ft_s) / (2.0 * d);
        let e = rel(s0.drho_dh, fd1).max(rel(s0.d2rho_dh2, fd2));
        let ea = (s0.da_dh - fda).abs() / 1e-3;
        worst = worst.max(e).max(ea);
        z += 3_137.0;
    }
    eprintln!("us76 d rho, d2 rho, da vs central differences: {worst:.3e}");
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn us76_density_gradient_jumps_at_layer_boundaries() {
    let atm = Us76::new();
    let mut jumps = Vec::new();
    for &hb in &LAYER_BOUNDARIES_GEOPOTENTIAL_M[1..7] {
        let z = geometric_from_geopotential_m(hb);
        let below = atm.eval(m_to_ft(z - 1e-3)).drho_dh;
        let above = atm.eval(m_to_ft(z + 1e-3)).drho_dh;
        jumps.push((above - below).abs() / below.abs());
    }
    eprintln!("exact d rho/dh relative jumps at the layer boundaries: {jumps:?}");
    let (mn, mx) = jumps
        .iter()
        .fold((1.0f64, 0.0f64), |(a, b), &j| (a.min(j), b.max(j)));
    assert!(mn > 0.02 && mx < 0.25, "{jumps:?}");
}

#[test]
fn table1km_reproduces_the_seed_table() {
    let t = Atmosphere::new(AtmosphereKind::Table1km);
    let exact = Us76::new();
    // Exact at the nodes.
    for km in [0.0, 1.0, 11.0, 25.0, 86.0, 120.0, 500.0] {
        let h = km_to_ft(km);
        let e = rel(t.eval(h).density_slug_ft3, exact.eval(h).density_slug_ft3);
        assert!(e < 1e-9, "{km} km: {e}");
    }
    // Between nodes: the seed's ~2e-3 density error, and d rho/dh jumps at the nodes.
    let mut worst = 0.0f64;
    let mut z = 0.0;
    while z < 120_000.0 {
        let h = m_to_ft(z);
        worst = worst.max(rel(
            t.eval(h).density_slug_ft3,
            exact.eval(h).density_slug_ft3,
        ));
        z += 50.0;
    }
    eprintln!("table1km worst density error 0-120 km: {worst:.3e}");
    assert!(worst > 2e-4 && worst < 5e-3, "{worst}");
    let h = km_to_ft(30.0);
    let jump = rel(t.eval(h - 0.01).drho_dh, t.eval(h + 0.01).drho_dh);
    assert!(jump > 1e-4, "{jump}");
}

#[test]
fn smooth_within_1e3_of_us76_over_0_to_120_km() {
    let s = Atmosphere::new(AtmosphereKind::Smooth);
    let e = Us76::new();
    let mut worst = [0.0f64; 4];
    let mut z = 0.0;
    while z <= 120_000.0 {
        let h = m_to_ft(z);
        let (a, b) = (s.eval(h), e.eval(h));
        let r = [
            rel(a.temperature_r, b.temperature_r),
            rel(a.pressure_psf, b.pressure_psf),
            rel(a.density_slug_ft3, b.density_slug_ft3),
            rel(a.speed_of_sound_ft_s, b.speed_of_sound_ft_s),
        ];
        for i in 0..4 {
            worst[i] = worst[i].max(r[i]);
        }
        z += 10.0;
    }
    eprintln!("smooth vs us76 worst rel err (T,p,rho,a) 0-120 km: {worst:?}");
    for w in worst {
        assert!(w < 1e-3, "{worst:?}");
    }
}

#[test]
fn smooth_derivatives_continuous_at_every_layer_boundary_and_knot() {
    let s = Smooth::new();
    let mut pts: Vec<f64> = LAYER_BOUNDARIES_GEOPOTENTIAL_M[1..]
        .iter()
        .map(|&h| geometric_from_geopotential_m(h))
        .collect();
    pts.extend([
        86_000.0, 91_000.0, 100_000.0, 110_000.0, 115_000.0, 120_000.0, 150_000.0, 500_000.0,
    ]);
    pts.extend(
        s.knots_m()
            .into_iter()
            .filter(|&z| z > -4_000.0 && z < 999_000.0),
    );
    let mut worst = 0.0f64;
    for z in pts {
        let h = m_to_ft(z);
        let eps = 1e-6;
        let (a, b) = (s.eval(h - eps), s.eval(h + eps));
        // jumps relative to the local scale of each quantity
        let j1 = (a.drho_dh - b.drho_dh).abs() / a.drho_dh.abs();
        let j2 = (a.d2rho_dh2 - b.d2rho_dh2).abs() / a.d2rho_dh2.abs();
        let j3 = (a.da_dh - b.da_dh).abs() / (a.speed_of_sound_ft_s / 1.0e5);
        worst = worst.max(j1).max(j2).max(j3);
    }
    eprintln!("smooth model derivative jumps at boundaries and knots: {worst:.3e}");
    assert!(worst < 1e-7, "{worst}");
    // the exact model, for contrast, jumps
    let e = Us76::new();
    let z = m_to_ft(geometric_from_geopotential_m(11_000.0));
    assert!(rel(e.eval(z - 1e-3).drho_dh, e.eval(z + 1e-3).drho_dh) > 0.02);
}

#[test]
fn out_of_range_flagged() {
    let a = Atmosphere::default();
    assert!(a.eval(km_to_ft(1200.0)).out_of_range);
    assert!(a.eval(km_to_ft(-6.0)).out_of_range);
    assert!(!a.eval(km_to_ft(30.0)).out_of_range);
    assert!(a.eval(km_to_ft(1200.0)).density_slug_ft3 > 0.0);
}
