//! numpy input checking and copying: shapes, dtype coercion and finiteness, with messages
//! that name the argument and the expected shape.
//!
//! Inputs are copied (with the GIL held) into Rust-owned buffers before the GIL is released,
//! so another Python thread mutating the caller's array cannot race the evaluation.

use numpy::{AllowTypeChange, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A batch of rows of fixed width, row-major (`data[i * width + j]`).
pub struct Rows {
    /// Row-major values.
    pub data: Vec<f64>,
    /// Number of rows.
    pub n: usize,
    /// Values per row.
    pub width: usize,
    /// False when the caller passed one row as a 1-D array (results are then unbatched).
    pub batched: bool,
}

impl Rows {
    /// Row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.width..(i + 1) * self.width]
    }
}

/// A shape as Python prints it: `(3,)`, `(4, 3)`.
pub fn shape_text(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(|s| s.to_string()).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// Any array-like of numbers as a float64 array (lists, ints and float32 are converted).
pub fn as_f64<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    obj.extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>()
        .map_err(|e| {
            PyValueError::new_err(format!(
                "{what}: expected an array of numbers ({})",
                e.value(obj.py())
            ))
        })
}

/// Error naming the first non-finite entry (`what[row, col]` for `width > 1`).
pub fn check_finite(values: &[f64], width: usize, what: &str) -> PyResult<()> {
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        let v = values[k];
        let at = if width > 1 {
            format!("[{}, {}]", k / width, k % width)
        } else {
            format!("[{k}]")
        };
        return Err(PyValueError::new_err(format!(
            "{what}{at} is {v}; all entries must be finite"
        )));
    }
    Ok(())
}

/// An `(N, width)` array (or one row of shape `(width,)`) as [`Rows`]; checks shape and
/// finiteness. With `width == 1` a 1-D array of any length is N rows.
pub fn rows(obj: &Bound<'_, PyAny>, width: usize, what: &str) -> PyResult<Rows> {
    let arr = as_f64(obj, what)?;
    let shape = arr.shape().to_vec();
    let (n, batched) = match shape.as_slice() {
        [n, w] if *w == width => (*n, true),
        [n] if width == 1 => (*n, true),
        [w] if *w == width => (1, false),
        _ => {
            return Err(PyValueError::new_err(format!(
                "{what} must have shape (N, {width}) or ({width},); got {}",
                shape_text(&shape)
            )));
        }
    };
    let view = arr.as_array();
    let data: Vec<f64> = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    check_finite(&data, if batched { width } else { 1 }, what)?;
    Ok(Rows {
        data,
        n,
        width,
        batched,
    })
}

/// An array of any shape, flattened in C order, with its shape; checks finiteness.
pub fn flat(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let arr = as_f64(obj, what)?;
    let shape = arr.shape().to_vec();
    let view = arr.as_array();
    let data: Vec<f64> = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    check_finite(&data, 1, what)?;
    Ok((data, shape))
}

/// Two batches must have the same number of rows.
pub fn same_rows(a: &Rows, b: &Rows, what_a: &str, what_b: &str) -> PyResult<()> {
    if a.n != b.n || a.batched != b.batched {
        return Err(PyValueError::new_err(format!(
            "{what_a} has {} row(s){} and {what_b} has {}{}; they must match",
            a.n,
            if a.batched { "" } else { " (1-D)" },
            b.n,
            if b.batched { "" } else { " (1-D)" },
        )));
    }
    Ok(())
}
