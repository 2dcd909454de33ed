//! Node slopes, computed once when a table is built: the seed's secant rule
//! (Eqs. V.1-V.2) and Fritsch-Carlson monotone slopes, as 1-D operators, and
//! their application along one axis of an N-D row-major array. The tensor
//! scheme's cross derivatives come from applying the 1-D operator
//! successively along each axis in the derivative's mask.

use crate::options::Slopes;

/// Slopes of `y(x)` at the nodes by the seed's rule: interior nodes get the
/// secant through the two neighbours, `(y[i+1]-y[i-1])/(x[i+1]-x[i-1])`
/// (Eq. V.1); end nodes the slope of the last interval (Eq. V.2).
pub fn draper_slopes(x: &[f64], y: &[f64], out: &mut [f64]) {
    let n = x.len();
    debug_assert!(n >= 2 && y.len() == n && out.len() == n);
    out[0] = (y[1] - y[0]) / (x[1] - x[0]);
    out[n - 1] = (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]);
    for i in 1..n - 1 {
        out[i] = (y[i + 1] - y[i - 1]) / (x[i + 1] - x[i - 1]);
    }
}

/// Fritsch-Carlson (1980) monotone slopes: the Eq. V.1/V.2 slopes, set to
/// zero at local extrema of the data and next to flat intervals, then every
/// interval's pair `(alpha, beta) = (m_i, m_{i+1}) / delta_i` is scaled back
/// into the circle `alpha^2 + beta^2 <= 9`, which makes the cubic Hermite
/// interpolant monotone on every interval where the data are.
pub fn monotone_slopes(x: &[f64], y: &[f64], out: &mut [f64]) {
    let n = x.len();
    draper_slopes(x, y, out);
    let delta = |i: usize| (y[i + 1] - y[i]) / (x[i + 1] - x[i]);
    for i in 1..n - 1 {
        if delta(i - 1) * delta(i) <= 0.0 {
            out[i] = 0.0;
        }
    }
    for i in 0..n - 1 {
        let d = delta(i);
        if d == 0.0 {
            out[i] = 0.0;
            out[i + 1] = 0.0;
            continue;
        }
        let a = out[i] / d;
        let b = out[i + 1] / d;
        let s = a * a + b * b;
        if s > 9.0 {
            let tau = 3.0 / s.sqrt();
            out[i] = tau * a * d;
            out[i + 1] = tau * b * d;
        }
    }
}

/// Apply the 1-D slope rule along axis `k` of the row-major array `src`
/// (shape `dims`, last axis fastest) into `dst`.
pub(crate) fn along_axis(
    rule: Slopes,
    dims: &[usize],
    points: &[f64],
    k: usize,
    src: &[f64],
    dst: &mut [f64],
) {
    let n = dims[k];
    let stride: usize = dims[k + 1..].iter().product();
    let outer: usize = dims[..k].iter().product();
    let mut line = vec![0.0; n];
    let mut res = vec![0.0; n];
    for o in 0..outer {
        for inner in 0..stride {
            let start = o * n * stride + inner;
            for i in 0..n {
                line[i] = src[start + i * stride];
            }
            match rule {
                Slopes::Draper => draper_slopes(points, &line, &mut res),
                Slopes::MonotoneFritschCarlson => monotone_slopes(points, &line, &mut res),
            }
            for i in 0..n {
                dst[start + i * stride] = res[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_v1_v2() {
        let x = [0.0, 1.0, 3.0, 4.0];
        let y = [0.0, 2.0, 2.0, 5.0];
        let mut m = [0.0; 4];
        draper_slopes(&x, &y, &mut m);
        assert_eq!(m, [2.0, 2.0 / 3.0, 3.0 / 3.0, 3.0]);
    }

    #[test]
    fn monotone_zero_at_extremum_and_flat() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [0.0, 1.0, 0.0, 0.0, 1.0];
        let mut m = [0.0; 5];
        monotone_slopes(&x, &y, &mut m);
        assert_eq!(m[1], 0.0);
        assert_eq!(m[2], 0.0);
        assert_eq!(m[3], 0.0);
    }
}
