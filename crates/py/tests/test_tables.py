"""hsv.Table against scipy's RegularGridInterpolator, multilinear reproduction, finite
differences of the gradients, out-of-range reporting and loading files."""

import warnings

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

import hsv
from conftest import DATA

SCHEMES = ["draper", "tensor", "linear"]
SLOPES = ["draper", "monotone"]


def random_grid(rng, shape, lo=-2.0, hi=3.0):
    """Non-uniform strictly increasing axes."""
    axes = []
    for n in shape:
        steps = rng.uniform(0.3, 1.7, n - 1)
        a = np.concatenate([[0.0], np.cumsum(steps)])
        axes.append(lo + (hi - lo) * a / a[-1])
    return axes


def inside(rng, axes, n):
    return np.column_stack([rng.uniform(a[0], a[-1], n) for a in axes])


@pytest.mark.parametrize("shape", [(7,), (5, 6), (4, 5, 6), (3, 4, 3, 5)])
def test_linear_scheme_matches_scipy_linear(rng, shape):
    axes = random_grid(rng, shape)
    values = rng.normal(size=shape)
    t = hsv.Table(axes, values, scheme="linear")
    pts = inside(rng, axes, 5000)
    # include grid nodes and boundary faces
    pts[:50] = np.column_stack([rng.choice(a, 50) for a in axes])
    v, g = t.eval(pts)
    ref = RegularGridInterpolator(axes, values, method="linear")(pts)
    assert v.shape == (5000,) and g.shape == (5000, len(shape))
    err = np.max(np.abs(v - ref))
    assert err <= 1e-12, err


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("slopes", SLOPES)
def test_multilinear_data_reproduced_exactly(rng, scheme, slopes):
    axes = random_grid(rng, (5, 4, 6))
    c = rng.normal(size=8)

    def f(x, y, z):
        return c[0] + c[1] * x + c[2] * y + c[3] * z + c[4] * x * y + c[5] * x * z + c[6] * y * z + c[7] * x * y * z

    def grad(x, y, z):
        return np.column_stack(
            [
                c[1] + c[4] * y + c[5] * z + c[7] * y * z,
                c[2] + c[4] * x + c[6] * z + c[7] * x * z,
                c[3] + c[5] * x + c[6] * y + c[7] * x * y,
            ]
        )

    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    t = hsv.Table(axes, f(X, Y, Z), scheme=scheme, slopes=slopes)
    pts = inside(rng, axes, 4000)
    v, g = t.eval(pts)
    exact = f(*pts.T)
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(v - exact)) <= 1e-12 * scale
    assert np.max(np.abs(g - grad(*pts.T))) <= 1e-11 * scale


@pytest.mark.parametrize("scheme", SCHEMES)
def test_gradients_match_finite_differences(rng, scheme):
    axes = [np.linspace(0.0, 3.0, 9), np.geomspace(1.0, 8.0, 7), np.linspace(-1.0, 1.0, 6)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    t = hsv.Table(axes, np.sin(X) * np.log(Y) + np.cos(2 * Z) * X, scheme=scheme)
    pts = inside(rng, axes, 400)
    _, g = t.eval(pts)
    h = 1e-6
    fd = np.empty_like(g)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd[:, k] = (t.eval(pts + e)[0] - t.eval(pts - e)[0]) / (2 * h)
    err = np.abs(g - fd)
    # a stencil that straddles a cell face sees the one-sided slopes (C0 schemes): none here
    assert np.max(err) < 1e-7, np.max(err)


def test_gradients_finite_differences_one_dimensional(rng):
    x = np.linspace(0, 10, 11)
    t = hsv.Table([x], np.exp(-x / 4), scheme="tensor")
    p = rng.uniform(0.1, 9.9, 100)
    v, g = t.eval(p)  # 1-D table: a 1-D array is N points
    assert v.shape == (100,) and g.shape == (100, 1)
    fd = (t.eval(p + 1e-6)[0] - t.eval(p - 1e-6)[0]) / 2e-6
    assert np.max(np.abs(g[:, 0] - fd)) < 1e-8


def test_out_of_range_clamp_warns_and_masks():
    axes = [np.linspace(0, 1, 5), np.linspace(10, 20, 3)]
    X, Y = np.meshgrid(*axes, indexing="ij")
    t = hsv.Table(axes, X + 0.1 * Y, names=["mach", "q_psf"], name="ct")
    pts = np.array([[0.5, 15.0], [1.5, 15.0], [0.5, 5.0]])
    with pytest.warns(hsv.OutOfRangeWarning, match=r"table `ct`: 1 of 3 points outside axis `mach` range \[0, 1\]"):
        v, g, m = t.eval(pts, mask=True)
    assert m.tolist() == [[False, False], [True, False], [False, True]]
    assert v[1] == pytest.approx(1.0 + 1.5)  # clamped to mach = 1
    assert g[1, 0] == 0.0 and g[2, 1] == 0.0  # zero slope along clamped axes
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        t.eval(pts[:1])  # inside: no warning


def test_out_of_range_linear_extrapolates_per_axis():
    axes = [np.linspace(0, 1, 5), np.linspace(10, 20, 3)]
    X, Y = np.meshgrid(*axes, indexing="ij")
    t = hsv.Table(axes, 2 * X + 0.1 * Y, scheme="linear", extrapolate=["linear", "error"])
    assert t.extrapolate == ["linear", "error"]
    with pytest.warns(hsv.OutOfRangeWarning, match="policy: linear"):
        v, g = t.eval([[2.0, 15.0]])
    assert v[0] == pytest.approx(4.0 + 1.5) and g[0, 0] == pytest.approx(2.0)
    with pytest.raises(ValueError, match=r"x1 = 25 is outside the table range \[10, 20\] \(policy: error\)"):
        t.eval([[0.5, 15.0], [0.5, 25.0]])


def test_error_policy_names_axis_and_range():
    t = hsv.Table([np.linspace(0, 1, 3)], [0.0, 1.0, 4.0], extrapolate="error", names=["alpha_deg"], name="cl")
    with pytest.raises(ValueError, match=r"point 1: table `cl`: alpha_deg = -0.5 is outside the table range \[0, 1\]"):
        t.eval(np.array([0.5, -0.5]))


def test_load_csv_and_toml(tmp_path):
    csv = tmp_path / "t.csv"
    csv.write_text("# axes: x, y\nx,y,a,b\n0,0,1,5\n0,1,2,6\n1,0,3,7\n1,1,4,8\n")
    ta = hsv.Table.load(csv, var="a", scheme="linear")
    assert ta.axis_names == ["x", "y"] and ta.name == "a"
    v, _ = ta.eval([[0.5, 0.5]])
    assert v[0] == pytest.approx(2.5)
    with pytest.raises(ValueError, match="the file has 2 variables \\(a, b\\); pass var=NAME"):
        hsv.Table.load(csv)
    with pytest.raises(ValueError, match="no variable `c`; the file has: a, b"):
        hsv.Table.load(str(csv), var="c")
    toml = tmp_path / "t.toml"
    toml.write_text('[[axis]]\nname = "x"\nvalues = [0.0, 1.0, 2.0]\n[vars]\nf = [0.0, 1.0, 4.0]\n')
    tf = hsv.Table.load(toml, scheme="linear")
    assert tf.eval([1.5])[0][0] == pytest.approx(2.5)


def test_load_vehicle_table_file_matches_numpy_construction():
    t = hsv.Table.load(DATA / "winged-cone" / "aero_basic.csv", var="cl", scheme="tensor")
    mach, alpha = t.axes
    assert t.axis_names == ["mach", "alpha_deg"]
    # the same grid rebuilt from numpy arrays evaluates identically
    nodes_v, _ = t.eval(np.array(np.meshgrid(mach, alpha, indexing="ij")).reshape(2, -1).T)
    t2 = hsv.Table([mach, alpha], nodes_v.reshape(len(mach), len(alpha)), scheme="tensor")
    pts = np.column_stack([np.linspace(mach[0], mach[-1], 301), np.linspace(alpha[0], alpha[-1], 301)])
    assert np.array_equal(t.eval(pts)[0], t2.eval(pts)[0])


def test_input_layouts_agree(rng):
    axes = random_grid(rng, (4, 5, 6))
    t = hsv.Table(axes, rng.normal(size=(4, 5, 6)))
    pts = inside(rng, axes, 1000)
    v, g = t.eval(pts)
    for other in (np.asfortranarray(pts), pts.tolist(), np.repeat(pts, 2, axis=0)[::2]):
        v2, g2 = t.eval(other)
        assert np.array_equal(v, v2) and np.array_equal(g, g2)
    p32 = pts.astype(np.float32)  # converted to float64
    assert np.array_equal(t.eval(p32)[0], t.eval(p32.astype(np.float64))[0])
    v1, g1 = t.eval(pts[3])  # one point as a 1-D array
    assert v1.shape == (1,) and g1.shape == (1, 3) and v1[0] == v[3]
    # large batch (parallel path) equals small batches
    big = inside(rng, axes, 20000)
    vb, gb = t.eval(big)
    vs = np.concatenate([t.eval(big[i : i + 1000])[0] for i in range(0, 20000, 1000)])
    assert np.array_equal(vb, vs)


def test_properties_and_repr():
    t = hsv.Table([[0, 1, 2], [0, 1]], np.zeros((3, 2)), scheme="tensor", slopes="monotone", names=["a_deg", "b"], name="z")
    assert (t.ndim, t.name, t.scheme, t.slopes, t.axis_names) == (2, "z", "tensor", "monotone", ["a_deg", "b"])
    assert [a.tolist() for a in t.axes] == [[0, 1, 2], [0, 1]]
    assert "a_deg[3: 0..2]" in repr(t)


def test_empty_and_scalar_inputs():
    t = hsv.Table([[0.0, 1.0, 2.0], [0.0, 1.0]], np.arange(6.0).reshape(3, 2))
    v, g = t.eval(np.zeros((0, 2)))
    assert v.shape == (0,) and g.shape == (0, 2) and t(np.zeros((0, 2))).shape == (0,)
    t1 = hsv.Table([[0.0, 1.0, 2.0]], [0.0, 1.0, 4.0], scheme="linear")
    assert t1(1.5).tolist() == [2.5] and t1([0.5, 1.5]).tolist() == [0.5, 2.5]


def test_flat_values_and_per_axis_policy_on_load(tmp_path):
    grid = np.arange(6.0).reshape(3, 2)
    a = hsv.Table([[0, 1, 2], [0, 1]], grid, scheme="linear")
    b = hsv.Table([[0, 1, 2], [0, 1]], grid.ravel(), scheme="linear")  # C order, last axis fastest
    pts = [[0.3, 0.7], [1.9, 0.1]]
    assert np.array_equal(a(pts), b(pts))
    csv = tmp_path / "t.csv"
    csv.write_text("# axes: x, y\nx,y,a\n0,0,1\n0,1,2\n1,0,3\n1,1,4\n")
    t = hsv.Table.load(csv, extrapolate=["error", "clamp"])
    assert t.extrapolate == ["error", "clamp"]
    with pytest.raises(ValueError, match=r"x = 2 is outside the table range \[0, 1\]"):
        t.eval([[2.0, 0.5]])
