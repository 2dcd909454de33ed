#!/usr/bin/env python3
"""Build the hsv winged-cone tables (CSV long form) from the digitized TM-102610 sources.

Usage (from the repository root):
    python3 data/winged-cone/tools/build_tables.py [--check]

Reads  data/winged-cone/source/*.csv|*.toml  (copies of the digitizations, provenance in data/README.md)
Writes data/winged-cone/{aero_basic,aero_elevon,aero_cmq,propulsion_ct,propulsion_isp}.csv
With --check it also prints the fill-method validation figures quoted in data/README.md.

Every rule applied here is documented in data/README.md (section "winged-cone"); every point that is
not a digitized value carries a flag column (filled_* / fixed_* / resampled_*) equal to 1.
Standard library only (no numpy needed).
"""
import csv
import math
import os
import sys
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)  # data/winged-cone
SRC = os.path.join(ROOT, "source")

MACH = [0.3, 0.7, 0.9, 1.5, 2.5, 4.0, 6.0, 10.0, 15.0, 20.0, 24.2]
ALPHA = [-1.0, 0.0, 1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0]
DELTA = [-20.0, -10.0, 0.0, 10.0, 20.0]
# Common equivalence-ratio grid of the propulsion tables (union of the TM breakpoints at M >= 3.5
# plus intermediate nodes so that the cubic interpolant follows the TM's piecewise-linear curves).
PHI = [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 7.5, 10.0]
# Nominal TM phi breakpoints for the M >= 3.5 panels (digitized phi is within +-0.03 of these).
PHI_NOMINAL = [0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0]
# Degenerate dynamic-pressure axis: the digitization cannot attribute curves to q (see README).
Q_AXIS = [0.0, 5000.0]
ISP_PHI10_FILL_S = 100.0  # Isp at phi = 10 where not digitized (all digitized phi=10 values: 97-111 s)


def read_rows(name):
    with open(os.path.join(SRC, name)) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    return list(csv.DictReader(lines))


def num(s):
    s = (s or "").strip()
    return None if s == "" else float(s)


def fmt(v, nd=6):
    if v == 0:
        return "0"
    return f"{v:.{nd}g}"


def kesh_eval(K, regime, name, a, M, d=0.0):
    return sum(c * a**i * M**j * d**k for c, i, j, k, _ in K[regime][name]["terms"])


def write_csv(name, comments, header, rows):
    path = os.path.join(ROOT, name)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        for c in comments:
            f.write("# " + c + "\n")
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(r) + "\n")
    os.replace(tmp, path)
    print(f"wrote {os.path.relpath(path)} ({len(rows)} rows)")


def lin(xs, ys, x):
    """Piecewise-linear interpolation through sorted (xs, ys); linear extrapolation at both ends."""
    if x <= xs[0]:
        i = 0
    elif x >= xs[-1]:
        i = len(xs) - 2
    else:
        i = max(j for j in range(len(xs) - 1) if xs[j] <= x)
    t = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + t * (ys[i + 1] - ys[i])


# ----------------------------------------------------------------------------------------------
def build_basic():
    rows = []
    for r in read_rows("tm102610_aero_basic_digitized.csv"):
        rows.append((float(r["mach"]), float(r["alpha_deg"]), r["cl"], r["cd"], r["cm"]))
    rows.sort()
    assert len(rows) == 99
    write_csv(
        "aero_basic.csv",
        [
            "winged-cone (NASA TM-102610, Shaughnessy et al. 1990) BASIC VEHICLE longitudinal aerodynamics",
            "source: TM-102610 Figs 7 (CL_a), 2 (CD_a), 21 (Cm_a about the moment reference centre), digitized from the NTRS scan",
            "  (copy: source/tm102610_aero_basic_digitized.csv); values copied unchanged, no point filled or smoothed",
            "units: coefficients nondimensional, S_ref = 3603 ft^2, c = 80 ft (Cm), MRC 124.01 ft from the nose; mach [-]; alpha_deg [deg]",
            "sign: Cm positive nose-up about the MRC; alpha positive nose-up",
            "axes: mach, alpha_deg",
        ],
        ["mach", "alpha_deg", "cl", "cd", "cm"],
        [[fmt(m), fmt(a), cl, cd, cm] for m, a, cl, cd, cm in rows],
    )


def build_cmq():
    rows = []
    for r in read_rows("tm102610_aero_cmq_digitized.csv"):
        rows.append((float(r["mach"]), float(r["alpha_deg"]), r["cmq_per_rad"]))
    rows.sort()
    assert len(rows) == 99
    write_csv(
        "aero_cmq.csv",
        [
            "winged-cone (NASA TM-102610) pitch-damping derivative Cmq of the basic vehicle",
            "source: TM-102610 Fig. 26, digitized (copy: source/tm102610_aero_cmq_digitized.csv); values copied unchanged",
            "  caveat of the digitization: M 20 and 24.2 overlap on the plot and carry the same value",
            "units: cmq_per_rad = dCm / d(q c / (2 V)) per radian, c = 80 ft; mach [-]; alpha_deg [deg]",
            "axes: mach, alpha_deg",
        ],
        ["mach", "alpha_deg", "cmq_per_rad"],
        [[fmt(m), fmt(a), v] for m, a, v in rows],
    )


def elevon_source():
    e = {}
    for r in read_rows("tm102610_aero_elevon_digitized.csv"):
        key = (float(r["mach"]), float(r["alpha_deg"]), float(r["delta_e_deg"]))
        e[key] = [num(r["dcl"]), num(r["dcd"]), num(r["dcm"])]
    assert len(e) == 495
    return e


def fill_dcl(e, K, key):
    """Keshmiri hypersonic elevon-CL fit, bias-corrected to the TM: K(M,a,d) + r, r = TM - K.
    r is interpolated linearly in alpha between the nearest digitized alphas at the same (Mach, delta)
    when there is one on each side; otherwise linearly in Mach between the nearest digitized Mach
    (>= 4) at the same (alpha, delta) (the nearest one only if one side has none).
    Every missing dCL point lies at M >= 6."""
    M, a, d = key
    kes = kesh_eval(K, "hypersonic", "CL_elevon", a, M, d)
    ra = {al: e[(M, al, d)][0] - kesh_eval(K, "hypersonic", "CL_elevon", al, M, d)
          for al in ALPHA if e[(M, al, d)][0] is not None}
    lo = [al for al in ra if al < a]
    hi = [al for al in ra if al > a]
    if lo and hi:
        a0, a1 = max(lo), min(hi)
        return kes + ra[a0] + (a - a0) / (a1 - a0) * (ra[a1] - ra[a0])
    res = {}
    for m in MACH:
        if m < 4.0:
            continue
        v = e[(m, a, d)][0]
        if v is not None:
            res[m] = v - kesh_eval(K, "hypersonic", "CL_elevon", a, m, d)
    lo = [m for m in res if m < M]
    hi = [m for m in res if m > M]
    if lo and hi:
        m0, m1 = max(lo), min(hi)
        r = res[m0] + (M - m0) / (m1 - m0) * (res[m1] - res[m0])
    else:
        r = res[max(lo)] if lo else res[min(hi)]
    return kes + r


def build_elevon(check):
    K = tomllib.load(open(os.path.join(SRC, "keshmiri_ghv_longitudinal_polynomials.toml"), "rb"))
    e = elevon_source()
    missing_cl = [k for k, v in e.items() if v[0] is None]
    assert all(k[0] >= 6.0 for k in missing_cl)
    if check:
        # leave-one-out validation of the dCL fill on every digitized M >= 6 point
        errs = []
        for k, v in e.items():
            if k[0] >= 6.0 and v[0] is not None:
                keep = v[0]
                v[0] = None
                errs.append(fill_dcl(e, K, k) - keep)
                v[0] = keep
        rms = math.sqrt(sum(x * x for x in errs) / len(errs))
        print(f"dCL fill leave-one-out (M>=6, n={len(errs)}): rms {rms:.5f}, max {max(map(abs, errs)):.5f}")
        errs = [kesh_eval(K, "hypersonic", "CL_elevon", k[1], k[0], k[2]) - v[0]
                for k, v in e.items() if k[0] >= 6.0 and v[0] is not None]
        rms = math.sqrt(sum(x * x for x in errs) / len(errs))
        print(f"  (plain Keshmiri fit on the same points: rms {rms:.5f}, max {max(map(abs, errs)):.5f})")
    filled_cl = set()
    for k in missing_cl:
        e[k][0] = round(fill_dcl(e, K, k), 5)
        filled_cl.add(k)
    # dCD = dCL tan(alpha - delta): the increment is a normal force on the deflected flap (TE up positive)
    if check:
        errs = [v[0] * math.tan(math.radians(k[1] - k[2])) - v[1]
                for k, v in e.items() if v[1] is not None and k not in filled_cl]
        rms = math.sqrt(sum(x * x for x in errs) / len(errs))
        print(f"dCD = dCL tan(alpha - delta) vs digitized dCD (n={len(errs)}): rms {rms:.5f}, max {max(map(abs, errs)):.5f}")
        errs = [kesh_eval(K, "hypersonic", "CD_elevon", k[1], k[0], k[2]) - v[1]
                for k, v in e.items() if v[1] is not None]
        rms = math.sqrt(sum(x * x for x in errs) / len(errs))
        print(f"  (Keshmiri hypersonic CD_elevon fit on the same points: rms {rms:.5f})")
    filled_cd = set()
    for k, v in e.items():
        if v[1] is None:
            v[1] = round(v[0] * math.tan(math.radians(k[1] - k[2])), 6)
            filled_cd.add(k)
    rows = []
    for k in sorted(e):
        dcl, dcd, dcm = e[k]
        rows.append([fmt(k[0]), fmt(k[1]), fmt(k[2]), fmt(dcl, 5), fmt(dcd, 5), fmt(dcm, 5),
                     "1" if k in filled_cl else "0", "1" if k in filled_cd else "0"])
    write_csv(
        "aero_elevon.csv",
        [
            "winged-cone (NASA TM-102610) ELEVON increments for ONE elevon (right-elevon figures; left = right, TM/seed symmetry)",
            "  the vehicle model adds left + right in unison: total increment = elevon_multiplier (2) x these values (seed V.B.1.b)",
            "source: TM-102610 Figs 8 (dCL), 3 (dCD), 22 (dCm about the MRC), digitized (copy: source/tm102610_aero_elevon_digitized.csv)",
            "sign: delta_e_deg positive = trailing edge UP (TM p.6): positive delta gives negative dCL and positive (nose-up) dCm",
            "units: coefficients nondimensional, S_ref = 3603 ft^2, c = 80 ft (dCm); mach [-]; alpha_deg, delta_e_deg [deg]",
            f"filled_dcl = 1: {len(filled_cl)} points not digitized (all M >= 6), filled by the Keshmiri hypersonic elevon-CL fit",
            "  bias-corrected to the TM: dCL = K(M,a,d) + r, r = (TM - K) interpolated linearly in alpha (same Mach, delta) where",
            "  bracketed, else in Mach (same alpha, delta) (data/README.md)",
            f"filled_dcd = 1: {len(filled_cd)} points not digitized, filled by dCD = dCL tan(alpha - delta) (normal-force increment on the",
            "  deflected flap), which reproduces the 99 digitized dCD points within 0.0003 rms (data/README.md)",
            "dCm is complete (no point filled). delta = 0 rows are the TM's own plotted increments (near, not exactly, zero)",
            "axes: mach, alpha_deg, delta_e_deg",
        ],
        ["mach", "alpha_deg", "delta_e_deg", "dcl", "dcd", "dcm", "filled_dcl", "filled_dcd"],
        rows,
    )
    return len(filled_cl), len(filled_cd)


def snap_phi(phi, mach):
    if mach >= 3.5:
        best = min(PHI_NOMINAL, key=lambda p: abs(p - phi))
        assert abs(best - phi) <= 0.04, (mach, phi)
        return best
    return phi


def build_ct():
    by_mach = {}
    for r in read_rows("tm102610_fig34_CT_digitized.csv"):
        m = float(r["mach"])
        by_mach.setdefault(m, []).append(
            (snap_phi(float(r["phi"]), m), float(r["ct_ft2_mid"]), float(r["ct_ft2_min"]), float(r["ct_ft2_max"])))
    rows = []
    n_res = n_fix = 0
    for m in sorted(by_mach):
        pts = sorted(by_mach[m])
        # CT(phi ~ 0) := 0 (digitized values are within the read uncertainty of zero; a nonzero value gives
        # thrust without fuel or, if negative, negative fuel flow). The point is moved to phi = 0 exactly.
        fixed0 = abs(pts[0][1]) > 0.0 or pts[0][0] != 0.0
        pts[0] = (0.0, 0.0, 0.0, 0.0)
        xs = [p[0] for p in pts]
        node_set = set(xs)
        for phi in PHI:
            mid = lin(xs, [p[1] for p in pts], phi)
            lo = lin(xs, [p[2] for p in pts], phi)
            hi = lin(xs, [p[3] for p in pts], phi)
            resampled = phi not in node_set
            fixed = phi == 0.0 and fixed0
            n_res += resampled
            n_fix += fixed
            for q in Q_AXIS:
                rows.append([fmt(phi), fmt(m), fmt(q), fmt(mid, 6), fmt(lo, 6), fmt(hi, 6),
                             "1" if resampled else "0", "1" if fixed else "0"])
    write_csv(
        "propulsion_ct.csv",
        [
            "winged-cone (NASA TM-102610) air-breathing engine thrust coefficient CT; thrust T = q * CT along the body x-axis",
            "source: TM-102610 Fig. 34 (CT vs fuel equivalence ratio, dynamic pressure and Mach), digitized marker centres",
            "  (copy: source/tm102610_fig34_CT_digitized.csv); the TM interpolates its deck linearly in phi",
            "units: phi [-] (fuel equivalence ratio), mach [-], q_psf [lbf/ft^2], ct_ft2 [ft^2]",
            "ct_ft2 = mid of the envelope over the plotted q curves; ct_min_ft2 / ct_max_ft2 = that envelope (kept for sensitivity studies)",
            "q_psf is a DEGENERATE axis (values repeated at q = 0 and 5000 psf): M <= 6 curves coincide for all q; at M >= 8 a spread",
            "  of +-1..20 % exists but the digitization cannot attribute the curves to q values (data/README.md)",
            "phi: M >= 3.5 digitized phi snapped to the TM breakpoints 0, 0.5, 1, 2, 3, 5, 10 (read within +-0.03); every Mach's points",
            "  are resampled piecewise-linearly onto the common phi grid: resampled = 1 where the node is not a digitized breakpoint",
            "fixed_zero = 1: CT at phi = 0 set to 0 (digitized -13..58 ft^2, within the +-72/29/14 ft^2 read uncertainty of zero)",
            "axes: phi, mach, q_psf",
        ],
        ["phi", "mach", "q_psf", "ct_ft2", "ct_min_ft2", "ct_max_ft2", "resampled", "fixed_zero"],
        rows,
    )
    return len(by_mach), n_res, n_fix


def build_isp():
    by_mach = {}
    for r in read_rows("tm102610_fig35_Isp_digitized.csv"):
        m = float(r["mach"])
        merged = "merged-markers" in (r["groups"] or "")
        by_mach.setdefault(m, []).append(
            (snap_phi(float(r["phi"]), m), float(r["isp_s_mid"]), float(r["isp_s_min"]), float(r["isp_s_max"]), merged))
    rows = []
    n_res = n_fill = 0
    for m in sorted(by_mach):
        pts = sorted(by_mach[m])
        filled_nodes = set()
        if m < 3.5:
            # M <= 3: the low-phi markers merge into one blob (phi only known to +-1.5): its value is taken
            # as a plateau from phi = 0 to the blob's phi.
            assert pts[0][4]
            pts.insert(0, (0.0,) + pts[0][1:])
            filled_nodes.add(0.0)
        if pts[-1][0] < 10.0:
            # phi = 10 not digitized (M 0.5 - 3): Isp(10) := 100 s (all digitized phi = 10 values are 97-111 s)
            pts.append((10.0, ISP_PHI10_FILL_S, ISP_PHI10_FILL_S, ISP_PHI10_FILL_S, False))
            filled_nodes.add(10.0)
        xs = [p[0] for p in pts]
        node_set = set(xs) - filled_nodes
        for phi in PHI:
            mid = lin(xs, [p[1] for p in pts], phi)
            lo = lin(xs, [p[2] for p in pts], phi)
            hi = lin(xs, [p[3] for p in pts], phi)
            filled = phi in filled_nodes
            resampled = (phi not in node_set) and not filled
            n_res += resampled
            n_fill += filled
            for q in Q_AXIS:
                rows.append([fmt(phi), fmt(m), fmt(q), fmt(mid, 6), fmt(lo, 6), fmt(hi, 6),
                             "1" if resampled else "0", "1" if filled else "0"])
    write_csv(
        "propulsion_isp.csv",
        [
            "winged-cone (NASA TM-102610) air-breathing engine specific impulse Isp; fuel flow = T / Isp (TM p.12)",
            "source: TM-102610 Fig. 35, digitized (copy: source/tm102610_fig35_Isp_digitized.csv)",
            "units: phi [-], mach [-], q_psf [lbf/ft^2], isp_s [s]",
            "isp_s = mid of the envelope over the plotted q curves; isp_min_s / isp_max_s = envelope (large at M 15-25, phi <= 1)",
            "q_psf is a DEGENERATE axis (values repeated at q = 0 and 5000 psf), see propulsion_ct.csv and data/README.md",
            "phi: M >= 3.5 snapped to the TM breakpoints; M <= 3 the low-phi markers merge (phi +-1.5): plateau from phi = 0 to the blob",
            "  (filled = 1 at phi = 0); phi = 10 not digitized for M 0.5-3: Isp := 100 s (filled = 1); resampled piecewise-linearly onto",
            "  the common phi grid (resampled = 1 where the node is not a digitized breakpoint)",
            "axes: phi, mach, q_psf",
        ],
        ["phi", "mach", "q_psf", "isp_s", "isp_min_s", "isp_max_s", "resampled", "filled"],
        rows,
    )
    return len(by_mach), n_res, n_fill


def main():
    check = "--check" in sys.argv
    build_basic()
    build_cmq()
    print("elevon filled (dCL, dCD):", build_elevon(check))
    print("CT (mach count, resampled nodes, phi=0 fixed) per q:", build_ct())
    print("Isp (mach count, resampled nodes, filled nodes) per q:", build_isp())


if __name__ == "__main__":
    main()
