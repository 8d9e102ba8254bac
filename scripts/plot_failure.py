#!/usr/bin/python3
"""Plot where the bonds of one or more runs failed (the failure patterns of the paper's Figures 16
and 18) from their broken_bonds.h5, one panel per run, side by side.

Each panel shows the failure points of a central slab of the specimen (|y - y_c| <= slab / 2,
y_c the mid-plane of all the runs' failure points) in the x-z plane, coloured by mode: tensile
(Eq. 20), shear (Eq. 21), both. --time keeps the failures up to a time per run (the paper shows
its patterns at chosen plate displacements); by default every failure of the log.

usage: plot_failure.py RUN [RUN ...] [--label A --label B ...] [--time T[,T...]] [--slab W]
                       [--out failure.png] [--dpi 150]
"""
import argparse
import os

import numpy as np

from ddem import Run, fail, main_guard

MODES = {1: ("tensile", "C3"), 2: ("shear", "C0"), 3: ("both", "k")}


def parse_list(text, count, name, convert=float):
    """A comma-separated option: one value for every run, or one per run."""
    values = [convert(v) for v in text.split(",")] if text else []
    if len(values) == 1:
        values *= count
    if values and len(values) != count:
        fail(f"--{name}: expected 1 or {count} values (one per run), got {len(values)}")
    return values


def select(log, y_centre, slab, until=None):
    """Indices of the failures within the slab |y - y_centre| <= slab / 2, at t <= until."""
    keep = np.abs(log.point[:, 1] - y_centre) <= 0.5 * slab
    if until is not None:
        keep &= log.time <= until
    return np.flatnonzero(keep)


def draw(logs, labels, out, times=None, slab=None, dpi=150):
    """Draws the panels of `logs` (BrokenBonds of the runs, at least one failure among them)
    into the image `out`; times: per run, failures up to that time (None: all); slab: m, the
    central slab's thickness (None: a tenth of the failure points' extent in y). Returns the
    number of failures shown in each panel."""
    times = times or [None] * len(logs)
    ys = np.concatenate([log.point[:, 1] for log in logs if len(log)])
    y_centre = 0.5 * (ys.min() + ys.max())
    slab = slab if slab is not None else 0.1 * (ys.max() - ys.min())
    if not slab > 0:
        fail(f"--slab: expected a positive thickness in m, got {slab}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(logs), figsize=(4.2 * len(logs), 5.2), squeeze=False)
    shown = []
    for ax, log, label, until in zip(axes[0], logs, labels, times):
        idx = select(log, y_centre, slab, until) if len(log) else np.array([], dtype=int)
        shown.append(len(idx))
        for mode, (name, colour) in MODES.items():
            m = idx[log.mode[idx] == mode] if len(idx) else idx
            if len(m):
                ax.scatter(log.point[m, 0], log.point[m, 2], s=2, color=colour,
                           label=f"{name} ({len(m)})")
        when = f"t <= {until * 1e3:.3g} ms" if until is not None else "whole run"
        ax.set_title(f"{label}\n{len(idx)} failures in the slab, {when}", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal")
        if len(idx):
            ax.legend(loc="upper right", fontsize=7, markerscale=3)
    fig.suptitle(f"bond failures, central slab |y - {y_centre:.3g}| <= {0.5 * slab:.3g} m",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return shown


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="run directories holding broken_bonds.h5")
    ap.add_argument("--label", action="append",
                    help="panel title, once per run in order (default: the directory names)")
    ap.add_argument("--time", help="s: failures up to this time, one for all runs or one per run")
    ap.add_argument("--slab", type=float,
                    help="m: thickness of the central slab shown (default: a tenth of the "
                         "failure points' extent in y)")
    ap.add_argument("--out", default="failure.png")
    ap.add_argument("--dpi", type=int, default=150)
    args = ap.parse_args()
    logs = [Run(d).broken_bonds for d in args.runs]
    for d, log in zip(args.runs, logs):
        if log is None:
            fail(f"'{d}': no broken_bonds.h5 (a run with bonds writes it)")
    labels = args.label or [os.path.basename(os.path.normpath(d)) for d in args.runs]
    if len(labels) != len(logs):
        fail(f"--label: expected {len(logs)} labels (one per run), got {len(labels)}")
    times = parse_list(args.time, len(logs), "time") or [None] * len(logs)
    if not any(len(log) for log in logs):
        fail("no bond failed in any of the runs: nothing to plot")
    draw(logs, labels, args.out, times, args.slab, args.dpi)
    print(args.out)


if __name__ == "__main__":
    main_guard(main)
