"""hsv.Vehicle: the 7- and 9-state models from Python. f_x and f_u match central finite
differences of f (evaluated from Python) at random states over the flight envelope; batches,
single rows and the trim are consistent; the vehicle file loads."""

import warnings

import numpy as np
import pytest

import hsv
from conftest import DATA, central_jacobian

R_REF_FT = 20_909_723.0  # the seed's reference radius (hsv_dynamics::planet::R_REF_FT)
G0_FT_S2 = 32.17404855643045
VEHICLE = hsv.Vehicle.winged_cone()


def random_states7(rng, n):
    """The envelope of hsv_dynamics::check: Mach 0.3-25, 0-80 km, gamma +-10 deg, any heading,
    alpha -1..12 deg, phi 0..2, 150,000-299,000 lbm."""
    h = rng.uniform(0.0, 80_000.0 / 0.3048, n)
    a = hsv.atmosphere(h, model="smooth", units="us")["speed_of_sound"]
    vel = rng.uniform(0.3, 25.0, n) * a
    gam = np.radians(rng.uniform(-10.0, 10.0, n))
    psi = rng.uniform(-np.pi, np.pi, n)
    x = np.column_stack(
        [
            R_REF_FT + h,
            rng.uniform(0.0, 2 * np.pi, n),
            rng.uniform(-1.2, 1.2, n),
            vel * np.cos(gam) * np.cos(psi),
            vel * np.cos(gam) * np.sin(psi),
            -vel * np.sin(gam),
            rng.uniform(150_000.0, 299_000.0, n) / G0_FT_S2,
        ]
    )
    u = np.column_stack([np.sqrt(rng.uniform(0.0, 2.0, n)), rng.uniform(-3.0, 3.0, n), np.radians(rng.uniform(-1.0, 12.0, n))])
    return x, u, gam


def random_states9(rng, n):
    x7, u7, gam = random_states7(rng, n)
    theta = gam + u7[:, 2]
    q = np.radians(rng.uniform(-5.0, 5.0, n))
    x = np.column_stack([x7[:, :6], theta, q, x7[:, 6]])
    u = np.column_stack([u7[:, :2], np.radians(rng.uniform(-20.0, 20.0, n)), np.radians(rng.uniform(-8.0, 8.0, n))])
    return x, u


def state_steps(x, angle_cols):
    """Central-difference steps: 1e-7 relative in r (a few ft: atmosphere curvature), 1e-5 rad
    in the angles (the f columns are small: round-off), 1e-6 relative elsewhere."""
    h = 1e-6 * np.maximum(np.abs(x), 100.0)
    h[:, 0] = 1e-7 * x[:, 0]
    h[:, angle_cols] = 1e-5
    return h


def column_scaled_error(j, jfd):
    """max |J - J_fd| / max |J column| per row (N,)."""
    scale = np.max(np.abs(j), axis=1, keepdims=True) + 1e-300
    return np.max(np.abs(j - jfd) / scale, axis=(1, 2))


def fd_check(model, x, u, angle_cols, **opts):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hsv.OutOfRangeWarning)
        warnings.simplefilter("ignore", hsv.TrimWarning)
        _, fx, fu = model(x, u, **opts)
        fdx = central_jacobian(lambda xx: model(xx, u, **opts)[0], x, state_steps(x, angle_cols))
        fdu = central_jacobian(lambda uu: model(x, uu, **opts)[0], u, 1e-6 * np.maximum(np.abs(u), 0.1))
    return column_scaled_error(np.concatenate([fx, fu], axis=2), np.concatenate([fdx, fdu], axis=2))


@pytest.mark.filterwarnings("ignore::hsv.OutOfRangeWarning")
def test_seven_state_jacobians_match_finite_differences(rng):
    x, u, _ = random_states7(rng, 200)
    err = fd_check(VEHICLE.seven_state, x, u, [1, 2])
    tr = VEHICLE.trim(x, u)
    print(f"7-state: worst column-scaled |J - J_fd| = {err.max():.2e} over 200 states ({tr['converged'].sum()} trimmed)")
    assert err.max() < 1e-5
    # both trimmed and untrimmed (delta_e at a limit) rows were exercised
    assert tr["converged"].sum() > 50 and (~tr["converged"]).sum() > 10


def test_nine_state_jacobians_match_finite_differences(rng):
    x, u = random_states9(rng, 200)
    err = fd_check(VEHICLE.nine_state, x, u, [1, 2, 6, 7])
    print(f"9-state: worst column-scaled |J - J_fd| = {err.max():.2e} over 200 states")
    assert err.max() < 1e-5


@pytest.mark.parametrize("opts", [dict(rocket=True), dict(j2=True, atmosphere="us76"), dict(airbreathing=False, aerodynamics=False)])
def test_jacobians_with_other_options(rng, opts):
    x, u = random_states9(rng, 40)
    assert fd_check(VEHICLE.nine_state, x, u, [1, 2, 6, 7], **opts).max() < 1e-5
    x7, u7, _ = random_states7(rng, 40)
    assert fd_check(VEHICLE.seven_state, x7, u7, [1, 2], **opts).max() < 1e-5


def test_fixed_elevon_jacobians(rng):
    x, u, _ = random_states7(rng, 60)
    err = fd_check(VEHICLE.seven_state, x, u, [1, 2], elevon=np.radians(-5.0))
    assert err.max() < 1e-5


def test_shapes_rows_and_batches_agree(rng):
    x, u, _ = random_states7(rng, 300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f, fx, fu = VEHICLE.seven_state(x, u)
        assert (f.shape, fx.shape, fu.shape) == ((300, 7), (300, 7, 7), (300, 7, 3))
        f1, fx1, fu1 = VEHICLE.seven_state(x[17], u[17])
        assert (f1.shape, fx1.shape, fu1.shape) == ((7,), (7, 7), (7, 3))
        # every row is independent of the batch it is in (fresh trim warm start per row)
        assert np.array_equal(f1, f[17]) and np.array_equal(fx1, fx[17]) and np.array_equal(fu1, fu[17])
        f2, _, _ = VEHICLE.seven_state(x[::-1], u[::-1])
        assert np.array_equal(f2[::-1], f)
        x9, u9 = random_states9(rng, 50)
        g, gx, gu = VEHICLE.nine_state(x9, u9)
        assert (g.shape, gx.shape, gu.shape) == ((50, 9), (50, 9, 9), (50, 9, 4))
        assert np.array_equal(VEHICLE.nine_state(x9[3], u9[3])[1], gx[3])


@pytest.mark.filterwarnings("ignore::hsv.OutOfRangeWarning")
def test_trim_batch(rng):
    x, u, _ = random_states7(rng, 100)
    t = VEHICLE.trim(x, u)
    assert set(t) == {"delta_e_rad", "residual", "converged", "ddelta_e", "evaluations"}
    assert t["ddelta_e"].shape == (100, 10) and t["converged"].dtype == bool
    c = t["converged"]
    assert np.all(np.abs(t["residual"][c]) <= 1e-13)
    lim = VEHICLE.limits
    d = t["delta_e_rad"]
    assert np.all((d >= lim["delta_e_min_rad"]) & (d <= lim["delta_e_max_rad"]))
    assert np.all(np.isin(d[~c], [lim["delta_e_min_rad"], lim["delta_e_max_rad"]]))
    assert np.all(t["ddelta_e"][~c] == 0.0)
    # the trimmed deflection is the one the 7-state model flies: fixing it reproduces f
    i = int(np.flatnonzero(c)[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hsv.OutOfRangeWarning)
        f_trim = VEHICLE.seven_state(x[i], u[i])[0]
        f_fixed = VEHICLE.seven_state(x[i], u[i], elevon=float(d[i]))[0]
    assert np.allclose(f_trim, f_fixed, rtol=1e-12, atol=1e-12)


@pytest.mark.filterwarnings("ignore::hsv.OutOfRangeWarning")
def test_no_trim_warns(rng):
    x, u, _ = random_states7(rng, 100)
    with pytest.warns(hsv.TrimWarning, match=r"rows have no elevon trim inside the deflection limits \(first: row"):
        VEHICLE.seven_state(x, u)


def test_load_vehicle_file_equals_embedded(rng):
    v = hsv.Vehicle.load(DATA / "winged-cone" / "vehicle.toml")
    assert v.name == VEHICLE.name and v.reference == VEHICLE.reference and v.rocket == VEHICLE.rocket
    x, u = random_states9(rng, 20)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert np.array_equal(v.nine_state(x, u)[0], VEHICLE.nine_state(x, u)[0])


def test_aero_propulsion_mass_properties():
    a = VEHICLE.aero(6.0, np.radians([0.0, 2.0, 4.0]), 0.0)
    assert a["cl"].shape == (3,) and a["dcl"].shape == (3, 3)
    assert np.all(np.diff(a["cl"]) > 0) and np.all(a["dcl"][:, 1] > 0)
    # d CL / d alpha [per rad] against finite differences from Python (points off the alpha
    # nodes: the tensor Hermite tables are C1, their second derivative jumps at nodes)
    al = np.radians(np.arange(-0.7, 11.5, 1.0))
    fd = (VEHICLE.aero(6.0, al + 1e-6, 0.0)["cl"] - VEHICLE.aero(6.0, al - 1e-6, 0.0)["cl"]) / 2e-6
    assert np.allclose(VEHICLE.aero(6.0, al, 0.0)["dcl"][:, 1], fd, rtol=1e-6, atol=1e-9)
    with pytest.warns(hsv.OutOfRangeWarning, match="propulsion.ct evaluated at mach = 25.3"):
        p = VEHICLE.propulsion(1.0, 25.3, 1000.0)
    assert p["ct_ft2"].shape == () and p["ct_ft2"] > 0
    m = VEHICLE.mass_properties([295_000.0])
    assert abs(m["x_cg_ft"][0] - 9.42) < 0.01


def test_empty_batches():
    f, fx, fu = VEHICLE.seven_state(np.zeros((0, 7)), np.zeros((0, 3)))
    assert (f.shape, fx.shape, fu.shape) == ((0, 7), (0, 7, 7), (0, 7, 3))
    f, fx, fu = VEHICLE.nine_state(np.zeros((0, 9)), np.zeros((0, 4)))
    assert (f.shape, fx.shape, fu.shape) == ((0, 9), (0, 9, 9), (0, 9, 4))
    assert VEHICLE.trim(np.zeros((0, 7)), np.zeros((0, 3)))["ddelta_e"].shape == (0, 10)


@pytest.mark.filterwarnings("ignore::hsv.OutOfRangeWarning")
def test_trim_derivative_matches_finite_differences(rng):
    x, u, _ = random_states7(rng, 200)
    t = VEHICLE.trim(x, u)
    xu = np.concatenate([x, u], axis=1)
    h = np.concatenate([state_steps(x, [1, 2]), 1e-6 * np.maximum(np.abs(u), 0.1)], axis=1)
    ok = t["converged"].copy()
    cols = []
    for j in range(10):
        p, m = xu.copy(), xu.copy()
        p[:, j] += h[:, j]
        m[:, j] -= h[:, j]
        tp, tm = VEHICLE.trim(p[:, :7], p[:, 7:]), VEHICLE.trim(m[:, :7], m[:, 7:])
        ok &= tp["converged"] & tm["converged"]  # a stencil that leaves the trim region is skipped
        cols.append((tp["delta_e_rad"] - tm["delta_e_rad"]) / (2 * h[:, j]))
    fd = np.stack(cols, axis=1)
    an = t["ddelta_e"][ok]
    # column-scaled: |error| over the largest |d delta_e / d z_j| of the batch (lon, lat, q..
    # columns are identically zero: delta_e does not depend on them)
    scale = np.max(np.abs(an), axis=0) + 1e-300
    err = np.max(np.abs(an - fd[ok]), axis=0) / scale
    print(f"trim derivative vs central differences: worst column-scaled error {err.max():.2e} ({ok.sum()} rows)")
    assert ok.sum() > 50
    assert err.max() < 1e-5, err
    assert np.all(an[:, [1, 2]] == 0.0)
