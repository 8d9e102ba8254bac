#!/usr/bin/python3
"""Plot a ddem time series (series.csv) to PNG files.

Writes <out>/series.png with one subplot per column against time, and, when the series has
both applied_load and shortening columns, <out>/load_shortening.png (load against shortening);
for a macro.csv (columns force_plate and height), <out>/force_displacement.png with the peak.
Axes carry the columns' units (ddem.units); columns that are zero in every row (the solver
columns of a lagged run, say) are left out unless named with --columns; the scenario's
reference values (scenario.resolved.yaml beside the CSV) are marked on their columns.
"""
import argparse
import math
import os

from ddem import Run, axis_label, fail, main_guard, make_dir, note, read_table, reference_marks


def find_csv(path):
    """A CSV file as given, or series.csv inside a run directory."""
    if os.path.isdir(path):
        candidate = os.path.join(path, "series.csv")
        if not os.path.isfile(candidate):
            fail(f"no series.csv in run directory '{path}'")
        return candidate
    if not os.path.isfile(path):
        fail(f"no such file or directory: '{path}'")
    return path


def grid_shape(n):
    """Rows and columns of a compact subplot grid for n plots (at most 4 across)."""
    ncols = min(n, 2 if n <= 4 else 3 if n <= 9 else 4)
    return math.ceil(n / ncols), ncols


def plan_columns(table, chosen=None, keep=()):
    """(columns to plot, all-zero columns left out): every column but time by default, less
    those that are zero in every row unless in `keep` (columns with a reference value); named
    columns (`chosen`) are all kept."""
    if chosen:
        return [c for c in chosen if c != "time"], []
    plotted, skipped = [], []
    for name in table.names:
        if name == "time":
            continue
        (skipped if not any(table[name]) and name not in keep else plotted).append(name)
    return plotted, skipped


def reference_text(ref, column):
    """The legend entry of a reference mark."""
    unit = axis_label(column)[len(column):].strip(" []")
    when = "" if ref.time is None else f" at t = {ref.time:.4g} s"
    return f"reference {ref.value:.4g} {unit}{when}".replace(" -", "")


def mark_reference(ax, ref, column, t_last):
    """The reference value as a dashed line, and a point at its time if the series reaches it."""
    ax.axhline(ref.value, color="C3", ls="--", lw=1, label=reference_text(ref, column))
    if ref.time is not None and ref.time <= t_last * (1 + 1e-9):
        ax.plot([ref.time], [ref.value], "o", color="C3")
    elif ref.time is not None:
        ax.set_title(f"{column} (reference time not reached)", fontsize=10)
    ax.legend(fontsize=7)


def main():
    parser = argparse.ArgumentParser(
        description="Plot a ddem time-series CSV (first line: column names) to PNG files: "
        "every column against time in one figure (series.png) and, if the columns "
        "applied_load and shortening exist, load against shortening (load_shortening.png).",
        epilog="example: plot_series.py runs/uniaxial --columns applied_load,kinetic_energy",
    )
    parser.add_argument("source", metavar="RUN_DIR_OR_CSV",
                        help="a run directory (its series.csv is read) or a CSV file")
    parser.add_argument("--out", metavar="DIR",
                        help="directory for the PNG files (default: the CSV's directory)")
    parser.add_argument("--columns", metavar="A,B,C",
                        help="comma-separated columns to plot against time (default: all "
                        "but those that are zero in every row)")
    parser.add_argument("--dpi", type=int, default=120, help="resolution of the PNGs (default 120)")
    args = parser.parse_args()

    path = find_csv(args.source)
    table = read_table(path)
    if table.incomplete_line is not None:
        # A run stopped mid-write can leave a short last line.
        note(f"warning: ignoring incomplete last line {table.incomplete_line}")
    names = table.names
    data = {name: table[name].tolist() for name in names}
    n_rows = len(table)
    if n_rows == 0:
        fail(f"'{path}' has a header but no data rows yet")

    named = None
    if args.columns:
        named = [c.strip() for c in args.columns.split(",") if c.strip()]
        unknown = [c for c in named if c not in data]
        if unknown:
            fail(f"no column {', '.join(unknown)} in '{path}' (columns: {', '.join(names)})")
    marks = reference_marks(Run(os.path.dirname(os.path.abspath(path))).scenario)
    chosen, skipped = plan_columns(table, named, keep=marks)
    if skipped:
        note(f"left out, zero in every row: {', '.join(skipped)}")
    if not chosen:
        fail("nothing to plot besides time" + (" (every other column is zero)" if skipped else ""))

    if "time" in data:
        x, x_label = data["time"], axis_label("time")
    else:
        note("warning: no 'time' column, plotting against row number")
        x, x_label = list(range(n_rows)), "row"

    out_dir = args.out or os.path.dirname(os.path.abspath(path))
    make_dir(out_dir)

    import matplotlib  # after argument checks, so --help and errors stay fast

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    nrows, ncols = grid_shape(len(chosen))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.8 * ncols, 3.2 * nrows), sharex=True,
                             squeeze=False)
    for ax, name in zip(axes.flat, chosen):
        ax.plot(x, data[name], lw=1.2, marker="." if n_rows < 50 else None)
        ax.set_title(name, fontsize=10)
        ax.set_ylabel(axis_label(name), fontsize=8)
        if name in marks and "time" in data:
            mark_reference(ax, marks[name], name, max(x))
        ax.grid(True, alpha=0.3)
        # Scientific notation keeps small times and loads from overlapping their neighbors.
        ax.ticklabel_format(style="sci", scilimits=(-3, 4), useOffset=False)
    for ax in axes.flat[len(chosen):]:
        ax.set_visible(False)
    # Label the bottom plot of each column, even where the grid has an empty last row.
    for ax in axes.flat[max(0, len(chosen) - ncols):len(chosen)]:
        ax.set_xlabel(x_label)
        ax.xaxis.set_tick_params(labelbottom=True)
    fig.suptitle(os.path.basename(path))
    fig.tight_layout()
    written.append(os.path.join(out_dir, "series.png"))
    fig.savefig(written[-1], dpi=args.dpi)
    plt.close(fig)

    def xy_plot(x, y, xlabel, ylabel, title, name, peak=False, x_reference=None):
        fig, ax = plt.subplots(figsize=(6, 4.5))
        ax.plot(x, y, lw=1.5)
        if x_reference is not None:
            ax.axvline(x_reference.value, color="C3", ls="--", lw=1,
                       label=reference_text(x_reference, "shortening"))
            ax.legend()
        if peak and y:
            k = max(range(len(y)), key=lambda i: y[i])
            ax.plot([x[k]], [y[k]], "o", color="C3", label=f"peak {y[k]:.4g} at {x[k]:.4g}")
            ax.legend()
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.ticklabel_format(style="sci", scilimits=(-3, 4), useOffset=False)
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        written.append(os.path.join(out_dir, name))
        fig.savefig(written[-1], dpi=args.dpi)
        plt.close(fig)

    if "applied_load" in data and "shortening" in data:
        xy_plot(data["shortening"], data["applied_load"], axis_label("shortening"),
                axis_label("applied_load"), "load vs shortening", "load_shortening.png",
                x_reference=marks.get("shortening"))
    # macro.csv of a plate compression: the paper's Figure 14 (force against plate displacement).
    if "force_plate" in data and "height" in data and data["height"]:
        h0 = data["height"][0]
        xy_plot([h0 - h for h in data["height"]], data["force_plate"],
                "plate displacement (m)", "force on the plate (N)",
                "force vs plate displacement", "force_displacement.png", peak=True)

    for f in written:
        print(f)


if __name__ == "__main__":
    main_guard(main)
