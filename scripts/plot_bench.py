#!/usr/bin/env python3
"""Plot settee-bench graph results.

    build/bin/settee-bench graph --json > graph.jsonl
    scripts/plot_bench.py graph.jsonl [-o graph]          # or: ... | scripts/plot_bench.py -

Reads JSON lines (one object per line; other lines, such as notes, are skipped) and writes:
  <out>_cost_t<T>.png   per-task cost (median ns) against graph size, log-log, one subplot per
                        shape, a line per runtime/strategy, for each thread count T measured;
  <out>_speedup.png     speedup of each runtime/strategy with T threads against 1 thread
                        (median with 1 / median with T) against graph size, one subplot per shape.
Rows are keyed by (shape, tasks, runtime, strategy, threads); repeated keys keep the last row.
Needs matplotlib (Debian: python3-matplotlib); renders without a display.
"""

import argparse
import json
import os
import math
import sys
from collections import defaultdict

try:
    import matplotlib
except ImportError:
    # A python3 first on PATH (pyenv, a venv) may lack Debian's python3-matplotlib: retry with
    # the system interpreter before giving up.
    if os.path.exists("/usr/bin/python3") and os.path.realpath(sys.executable) != os.path.realpath("/usr/bin/python3"):
        os.execv("/usr/bin/python3", ["/usr/bin/python3", os.path.abspath(__file__)] + sys.argv[1:])
    sys.exit("plot_bench: needs matplotlib (Debian: apt-get install python3-matplotlib)")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)
import matplotlib.ticker  # noqa: E402

RUNTIME_STYLE = {"settee": "-", "tbb": "--", "omp": "-.", "serial": ":"}


def read_rows(paths, bench):
    rows = []
    for path in paths:
        f = sys.stdin if path == "-" else open(path, "r", encoding="utf-8")
        with f:
            for line in f:
                line = line.strip()
                if not line.startswith("{"):
                    continue
                try:
                    r = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if r.get("bench") != bench or "median_ns_per_task" not in r:
                    continue
                rows.append(r)
    return rows


def series_name(r):
    return f"{r['runtime']} {r['strategy']}"


def grid(n):
    cols = min(4, n)
    return (n + cols - 1) // cols, cols


def style_for(names):
    """A stable colour per series, a line style per runtime."""
    cmap = plt.get_cmap("tab20" if len(names) > 10 else "tab10")
    return {name: (cmap(i % cmap.N), RUNTIME_STYLE.get(name.split(" ")[0], "-")) for i, name in enumerate(names)}


def subplots(shapes, title):
    nrows, ncols = grid(len(shapes))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.6 * nrows + 0.8), squeeze=False)
    for ax in axes.flat[len(shapes):]:
        ax.set_visible(False)
    fig.suptitle(title)
    return fig, axes


def finish(fig, axes, handles_from, out):
    handles, labels = handles_from.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(5, max(1, len(labels))), fontsize="small")
    fig.tight_layout(rect=(0, 0.04 + 0.025 * math.ceil(len(labels) / 5), 1, 0.96))
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(out)


def log_x(ax):
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def plot_cost(rows, threads, style, out):
    sel = [r for r in rows if r["threads"] == threads or r["runtime"] == "serial"]
    shapes = sorted({r["shape"] for r in sel})
    names = sorted(style)
    fig, axes = subplots(shapes, f"per-task cost vs graph size, {threads} thread(s) (serial: 1)")
    first = None
    for ax, shape in zip(axes.flat, shapes):
        data = defaultdict(dict)
        for r in sel:
            if r["shape"] == shape:
                data[series_name(r)][r["tasks"]] = r["median_ns_per_task"]
        for name in names:
            if name not in data:
                continue
            pts = sorted(data[name].items())
            colour, ls = style[name]
            ax.plot([p[0] for p in pts], [max(p[1], 1e-3) for p in pts], ls, marker="o", ms=3, color=colour, label=name)
        log_x(ax)
        ax.set_yscale("log")
        ax.set_title(shape)
        ax.set_xlabel("tasks")
        ax.set_ylabel("median ns per task")
        ax.grid(True, which="both", alpha=0.3)
        if first is None or len(ax.get_legend_handles_labels()[1]) > len(first.get_legend_handles_labels()[1]):
            first = ax
    finish(fig, axes, first, out)


def plot_speedup(rows, style, out):
    by_key = {}
    for r in rows:
        if r["runtime"] == "serial":
            continue
        by_key[(r["shape"], r["tasks"], series_name(r), r["threads"])] = r["median_ns_per_task"]
    thread_counts = sorted({k[3] for k in by_key if k[3] != 1})
    shapes = sorted({k[0] for k in by_key})
    names = sorted({k[2] for k in by_key})
    if not thread_counts or not shapes:
        return False
    fig, axes = subplots(shapes, "speedup: median ns/task with 1 thread / with T threads (above 1 = faster)")
    first = None
    markers = ["o", "s", "^", "D", "v"]
    for ax, shape in zip(axes.flat, shapes):
        for name in names:
            colour, ls = style[name]
            for i, t in enumerate(thread_counts):
                pts = []
                for (s, n, nm, th), v in by_key.items():
                    if s == shape and nm == name and th == t and (s, n, nm, 1) in by_key and v > 0:
                        pts.append((n, by_key[(s, n, nm, 1)] / v))
                if not pts:
                    continue
                pts.sort()
                label = name if len(thread_counts) == 1 else f"{name}, {t} thr"
                ax.plot([p[0] for p in pts], [p[1] for p in pts], ls, marker=markers[i % len(markers)], ms=3,
                        color=colour, label=label)
        ax.axhline(1.0, color="black", lw=0.8)
        log_x(ax)
        ax.set_title(shape)
        ax.set_xlabel("tasks")
        ax.set_ylabel(f"speedup {'/'.join(map(str, thread_counts))} vs 1")
        ax.grid(True, which="both", alpha=0.3)
        if first is None or len(ax.get_legend_handles_labels()[1]) > len(first.get_legend_handles_labels()[1]):
            first = ax
    finish(fig, axes, first, out)
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="*", default=["-"], help="JSON-lines files ('-' or nothing: stdin)")
    ap.add_argument("-o", "--out", default="bench", help="output file prefix (default: bench)")
    ap.add_argument("--bench", default="graph", help="which bench's rows to plot (default: graph)")
    args = ap.parse_args(argv)

    rows = [r for r in read_rows(args.inputs, args.bench) if "shape" in r]
    if not rows:
        print("plot_bench: no result rows with a shape found", file=sys.stderr)
        return 1
    style = style_for(sorted({series_name(r) for r in rows}))  # same colours in every figure
    for t in sorted({r["threads"] for r in rows if r["runtime"] != "serial"} or {1}):
        plot_cost(rows, t, style, f"{args.out}_cost_t{t}.png")
    if not plot_speedup(rows, style, f"{args.out}_speedup.png"):
        print("plot_bench: only one thread count measured; no speedup plot", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
