#!/usr/bin/env python3
"""Plot every winged-cone table to data/winged-cone/plots/*.png (needs matplotlib: pip install matplotlib).

Usage (from the repository root):  python3 data/winged-cone/tools/plot_tables.py
Grid nodes are drawn as markers; filled / fixed points (flag column = 1) as red crosses.
"""
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OUT = os.path.join(ROOT, "plots")


def load(name):
    with open(os.path.join(ROOT, name)) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    return [{k: float(v) for k, v in r.items()} for r in rows]


def uniq(rows, key):
    return sorted({r[key] for r in rows})


def save(fig, name):
    os.makedirs(OUT, exist_ok=True)
    path = os.path.join(OUT, name)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print("wrote", os.path.relpath(path))


def family(ax, rows, x, y, group, flag=None, label_fmt="{:g}", cmap="viridis", sel=None):
    groups = uniq(rows, group)
    cm = plt.get_cmap(cmap)
    for i, g in enumerate(groups):
        pts = sorted((r for r in rows if r[group] == g and (sel is None or sel(r))), key=lambda r: r[x])
        if not pts:
            continue
        c = cm(i / max(1, len(groups) - 1))
        ax.plot([p[x] for p in pts], [p[y] for p in pts], "-o", ms=2.5, lw=1, color=c, label=label_fmt.format(g))
        if flag:
            fl = [p for p in pts if p.get(flag, 0) > 0.5]
            ax.plot([p[x] for p in fl], [p[y] for p in fl], "x", color="red", ms=6, mew=1.5)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(alpha=0.3)


def plot_2d(name, table, vars_, title):
    rows = load(table)
    fig, axs = plt.subplots(2, len(vars_), figsize=(5 * len(vars_), 8), squeeze=False)
    for j, v in enumerate(vars_):
        family(axs[0][j], rows, "alpha_deg", v, "mach", label_fmt="M {:g}")
        family(axs[1][j], rows, "mach", v, "alpha_deg", label_fmt="a {:g}", cmap="plasma")
        axs[0][j].set_title(f"{v} vs alpha (per Mach)")
        axs[1][j].set_title(f"{v} vs Mach (per alpha)")
    axs[0][0].legend(fontsize=7, ncol=2)
    axs[1][0].legend(fontsize=7, ncol=2)
    fig.suptitle(title)
    save(fig, name)


def plot_elevon():
    rows = load("aero_elevon.csv")
    machs = uniq(rows, "mach")
    for v, flag in (("dcl", "filled_dcl"), ("dcd", "filled_dcd"), ("dcm", None)):
        fig, axs = plt.subplots(3, 4, figsize=(18, 12))
        for k, m in enumerate(machs):
            ax = axs[k // 4][k % 4]
            family(ax, [r for r in rows if r["mach"] == m], "alpha_deg", v, "delta_e_deg", flag=flag,
                   label_fmt="de {:g}", cmap="coolwarm")
            ax.set_title(f"M {m:g}")
        axs[0][0].legend(fontsize=7)
        ax = axs[2][3]
        family(ax, rows, "mach", v, "delta_e_deg", flag=flag, label_fmt="de {:g}", cmap="coolwarm",
               sel=lambda r: r["alpha_deg"] == 6.0)
        ax.set_title("alpha = 6 deg, vs Mach")
        fig.suptitle(f"ONE-elevon {v} vs alpha per deflection (TE up +); red x = filled")
        save(fig, f"aero_elevon_{v}.png")


def plot_prop(table, v, flags, name, title):
    rows = [r for r in load(table) if r["q_psf"] == 0.0]
    fig, axs = plt.subplots(1, 3, figsize=(18, 5.5))
    family(axs[0], rows, "phi", v, "mach", flag=flags[0], label_fmt="M {:g}", cmap="turbo")
    axs[0].set_title(f"{v} vs phi (per Mach); red x = {flags[0]}")
    axs[0].legend(fontsize=6, ncol=2)
    family(axs[1], rows, "phi", v, "mach", flag=flags[1], label_fmt="M {:g}", cmap="turbo", sel=lambda r: r["phi"] <= 3.0)
    axs[1].set_title(f"zoom phi <= 3; red x = {flags[1]}")
    family(axs[2], rows, "mach", v, "phi", label_fmt="phi {:g}", cmap="plasma",
           sel=lambda r: r["phi"] in (0.25, 0.5, 1.0, 1.5, 2.0, 3.0))
    axs[2].set_title(f"{v} vs Mach (per phi)")
    axs[2].legend(fontsize=7)
    fig.suptitle(title + " (q axis degenerate: q = 0 slice shown)")
    save(fig, name)


def main():
    plot_2d("aero_basic.png", "aero_basic.csv", ["cl", "cd", "cm"], "basic vehicle CL, CD, Cm (MRC)")
    plot_2d("aero_cmq.png", "aero_cmq.csv", ["cmq_per_rad"], "Cmq per rad of q c / 2V")
    plot_elevon()
    plot_prop("propulsion_ct.csv", "ct_ft2", ("resampled", "fixed_zero"), "propulsion_ct.png", "CT [ft^2]")
    plot_prop("propulsion_isp.csv", "isp_s", ("resampled", "filled"), "propulsion_isp.png", "Isp [s]")


if __name__ == "__main__":
    main()
