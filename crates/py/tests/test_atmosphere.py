"""hsv.atmosphere against the PyPI package ussa1976 below 86 km and against the reference
values in data/us76/ (whole range, including above 86 km where ussa1976's atomic-oxygen term
is wrong), units, shapes and derivatives."""

import numpy as np
import pytest

import hsv
from conftest import DATA

ussa1976 = pytest.importorskip("ussa1976")

# The Standard's sea-level mean molar mass is M0 = 28.9644 kg/kmol (NOAA-S/T 76-1562, Table 2
# footnote and Eq. 21). ussa1976 0.3.4 derives M0 from its composition table instead:
# 28.96442528 kg/kmol, 8.7e-7 high, which makes its pressure and density drift by
# 8.7e-7 * ln(p0/p), i.e. 1.09e-5 at 86 km. The comparison uses ussa1976 with the
# Standard's M0 (the same run-time fix that generated data/us76/). Below 80 km T == T_M; from
# 80 to 86 km the Standard's kinetic T = T_M M/M0 (Table 8), while ussa1976 returns T_M as `t`:
# there its `t` is compared with T_M = a^2 M0 / (gamma R*) of hsv, and hsv's kinetic T with
# the reference rows of data/us76 (test_reference_values).
M0_STANDARD = 0.0289644  # kg/mol
R_STAR = 8.31432  # J/(mol K)
GAMMA = 1.4


def ussa(z):
    import ussa1976.core as core

    saved = core.M0
    core.M0 = M0_STANDARD
    try:
        ds = ussa1976.compute(z=np.asarray(z, dtype=float), variables=["t", "p", "rho", "cs"])
    finally:
        core.M0 = saved
    return {k: ds[k].values for k in ("t", "p", "rho", "cs")}


def rel(a, b):
    return np.abs(a / b - 1.0)


def test_agrees_with_ussa1976_below_86_km(rng):
    z = rng.uniform(0.0, 86_000.0, 200)
    ref = ussa(z)
    a = hsv.atmosphere(z, model="us76", units="si")
    worst = {
        "pressure": rel(a["pressure"], ref["p"]).max(),
        "density": rel(a["density"], ref["rho"]).max(),
        "speed_of_sound": rel(a["speed_of_sound"], ref["cs"]).max(),
    }
    kinetic = z < 80_000.0
    worst["temperature (z < 80 km)"] = rel(a["temperature"][kinetic], ref["t"][kinetic]).max()
    tm = a["speed_of_sound"] ** 2 * M0_STANDARD / (GAMMA * R_STAR)
    worst["molecular temperature"] = rel(tm, ref["t"]).max()
    print("max relative difference vs ussa1976 (200 random z < 86 km):", worst)
    for k, w in worst.items():
        assert w < 1e-5, (k, w)


def test_ussa1976_as_shipped_differs_only_by_its_molar_mass(rng):
    """Unpatched ussa1976: the drift is the M0 effect predicted above (not a tolerance)."""
    z = rng.uniform(0.0, 86_000.0, 50)
    ds = ussa1976.compute(z=z, variables=["p"])
    a = hsv.atmosphere(z)
    drift = np.log(ds["p"].values / a["pressure"])
    predicted = -(ussa1976.constants.M0 / M0_STANDARD - 1.0) * np.log(101_325.0 / a["pressure"])
    assert np.max(np.abs(drift - predicted)) < 2e-7


def load_reference(units):
    path = DATA / "us76" / f"us76_reference_{units}.csv"
    lines = [l for l in path.read_text().splitlines() if not l.startswith("#")]
    names = lines[0].split(",")
    rows = [l.split(",") for l in lines[1:]]
    return {n: np.array([float(r[i]) for r in rows]) for i, n in enumerate(names) if n != "source"}


@pytest.mark.parametrize("units", ["si", "us"])
def test_reference_values(units):
    ref = load_reference(units)
    zcol = "z_m" if units == "si" else "z_ft"
    tcol, pcol, rcol, acol = (
        ("T_K", "p_Pa", "rho_kg_m3", "a_m_s") if units == "si" else ("T_R", "p_psf", "rho_slug_ft3", "a_ft_s")
    )
    z = ref[zcol]
    a = hsv.atmosphere(z, model="us76", units=units)
    low = z <= (86_000.0 if units == "si" else 86_000.0 / 0.3048) + 1e-6
    for key, col in [("temperature", tcol), ("pressure", pcol), ("density", rcol), ("speed_of_sound", acol)]:
        r = rel(a[key], ref[col])
        # below 86 km: the Standard's closed form; above: the reference's own accuracy is ~1e-3
        assert r[low].max() < 1e-8, (key, r[low].max())
        assert r[~low].max() < 1e-3, (key, r[~low].max())


def test_derivative_reference_values_below_86_km():
    ref = load_reference("si")
    z = ref["z_m"]
    # one-sided at layer boundaries in the reference: compare strictly inside layers
    inner = (z > 0) & (z < 86_000.0)
    boundaries = {11, 20, 32, 47, 51, 71}
    inner &= ~np.isin(np.round(ref["H_m"] / 1000.0, 6), list(boundaries))
    a = hsv.atmosphere(z[inner])
    for key, col in [("drho_dh", "drhodz_kg_m4"), ("da_dh", "dadz_1_s")]:
        r = ref[col][inner]
        err = np.abs(a[key] - r) / np.maximum(np.abs(r), 1e-300)
        ok = np.abs(r) > 0
        assert err[ok].max() < 1e-7, (key, err[ok].max())


@pytest.mark.parametrize("model", ["us76", "table1km", "smooth"])
def test_derivatives_match_finite_differences(rng, model):
    z = rng.uniform(1_000.0, 150_000.0, 200)
    a = hsv.atmosphere(z, model=model)
    p, m = hsv.atmosphere(z + 0.5, model=model), hsv.atmosphere(z - 0.5, model=model)
    for key, dkey in [("density", "drho_dh"), ("drho_dh", "d2rho_dh2"), ("speed_of_sound", "da_dh")]:
        fd = (p[key] - m[key]) / 1.0
        scale = np.abs(a[dkey]) + 1e-3 * np.abs(a[key]) / 7000.0
        err = np.abs(a[dkey] - fd) / scale
        # (us76 and table1km are piecewise; no +-0.5 m stencil of this seed straddles a break)
        assert err.max() < 1e-5, (model, key, err.max())


def test_units_and_models_consistent():
    z_m = np.array([0.0, 5_000.0, 30_000.0, 90_000.0])
    si = hsv.atmosphere(z_m, units="si")
    us = hsv.atmosphere(z_m / 0.3048, units="us")
    assert np.allclose(si["temperature"] * 1.8, us["temperature"], rtol=1e-14)
    assert np.allclose(si["pressure"], us["pressure"] * 47.880258980335843, rtol=1e-14)
    assert np.allclose(si["density"], us["density"] * 515.3788183931961, rtol=1e-14)
    assert np.allclose(si["speed_of_sound"], us["speed_of_sound"] * 0.3048, rtol=1e-14)
    assert np.allclose(si["drho_dh"], us["drho_dh"] * 515.3788183931961 / 0.3048, rtol=1e-13)
    assert np.allclose(si["d2rho_dh2"], us["d2rho_dh2"] * 515.3788183931961 / 0.3048**2, rtol=1e-13)
    assert np.allclose(si["da_dh"], us["da_dh"], rtol=1e-14)
    for model in ("table1km", "smooth"):
        m = hsv.atmosphere(z_m[:3], model=model)
        assert np.allclose(m["density"], si["density"][:3], rtol=2e-3), model


def test_shapes_scalars_and_out_of_range():
    a = hsv.atmosphere(0.0)
    assert a["pressure"].shape == () and float(a["pressure"]) == pytest.approx(101_325.0, rel=1e-12)
    assert set(a) == {"temperature", "pressure", "density", "speed_of_sound", "drho_dh", "d2rho_dh2", "da_dh", "out_of_range"}
    grid = np.linspace(0, 50_000, 12).reshape(3, 4)
    b = hsv.atmosphere(grid)
    assert all(v.shape == (3, 4) for v in b.values())
    assert np.array_equal(b["density"].ravel(), hsv.atmosphere(grid.ravel())["density"])
    with pytest.warns(hsv.OutOfRangeWarning, match=r"1 of 2 altitudes outside \[-5000"):
        c = hsv.atmosphere([0.0, 2.0e6])
    assert c["out_of_range"].tolist() == [False, True]
