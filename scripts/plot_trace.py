#!/usr/bin/env python3
"""Draw a Chrome Trace Event file as a per-worker timeline picture (PNG).

    scripts/plot_trace.py trace.json [-o trace.png] [--color-by cat|name] [--title TEXT]

Reads the JSON settee writes (CompiledGraph::write_chrome_trace): an object with "traceEvents"
(or a bare list of events). Complete events (ph "X": ts and dur in microseconds, tid = worker)
become bars, one row per tid; thread-name metadata events (ph "M", name "thread_name") label the
rows. Bars are coloured by category (or by task name with --color-by name), with a legend. Other
event kinds are ignored. Needs matplotlib (Debian: python3-matplotlib); renders without a display.
"""

import argparse
import json
import os
import sys
from collections import defaultdict

try:
    import matplotlib
except ImportError:
    # A python3 first on PATH (pyenv, a venv) may lack Debian's python3-matplotlib: retry with
    # the system interpreter before giving up.
    if os.path.exists("/usr/bin/python3") and os.path.realpath(sys.executable) != os.path.realpath("/usr/bin/python3"):
        os.execv("/usr/bin/python3", ["/usr/bin/python3", os.path.abspath(__file__)] + sys.argv[1:])
    sys.exit("plot_trace: needs matplotlib (Debian: apt-get install python3-matplotlib)")

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)

MAX_LEGEND = 20


def load_events(path):
    with open(path, "r", encoding="utf-8") if path != "-" else sys.stdin as f:
        data = json.load(f)
    if isinstance(data, dict):
        events = data.get("traceEvents", [])
    elif isinstance(data, list):
        events = data
    else:
        raise ValueError("not a Chrome trace: expected an object with traceEvents or a list of events")
    return events


def collect(events, color_by):
    """Returns bars[(tid, key)] = [(start_us, dur_us)], thread names, t0."""
    bars = defaultdict(list)
    names = {}
    t0 = None
    for e in events:
        if not isinstance(e, dict):
            continue
        ph = e.get("ph")
        if ph == "M" and e.get("name") == "thread_name":
            names[(e.get("pid", 0), e.get("tid", 0))] = e.get("args", {}).get("name", "")
        elif ph == "X" and "ts" in e:
            ts = float(e["ts"])
            dur = float(e.get("dur", 0.0))
            key = e.get("cat", "") if color_by == "cat" else e.get("name", "")
            bars[((e.get("pid", 0), e.get("tid", 0)), key or "(none)")].append((ts, dur))
            t0 = ts if t0 is None else min(t0, ts)
    return bars, names, (t0 or 0.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("trace", help="Chrome Trace Event JSON file ('-' for stdin)")
    ap.add_argument("-o", "--out", help="output PNG (default: the trace's name with .png)")
    ap.add_argument("--color-by", choices=["cat", "name"], default="cat", help="colour bars by category or task name")
    ap.add_argument("--title", help="figure title (default: the file name)")
    ap.add_argument("--width", type=float, default=14.0, help="figure width in inches")
    args = ap.parse_args(argv)

    events = load_events(args.trace)
    bars, names, t0 = collect(events, args.color_by)
    if not bars:
        print(f"plot_trace: no complete ('X') events in {args.trace}", file=sys.stderr)
        return 1

    threads = sorted({tid for tid, _ in bars})
    row = {tid: i for i, tid in enumerate(threads)}
    keys = sorted({key for _, key in bars})
    # Most frequent keys get their own colour and legend entry; the rest share grey.
    weight = defaultdict(float)
    for (_, key), spans in bars.items():
        weight[key] += sum(d for _, d in spans)
    ranked = sorted(keys, key=lambda k: -weight[k])
    cmap = plt.get_cmap("tab20" if len(ranked) > 10 else "tab10")
    colour = {k: cmap(i % cmap.N) for i, k in enumerate(ranked[:MAX_LEGEND])}
    other = (0.6, 0.6, 0.6, 1.0)

    height = max(2.5, 0.45 * len(threads) + 1.5)
    fig, ax = plt.subplots(figsize=(args.width, height))
    end = 0.0
    total = 0
    for (tid, key), spans in bars.items():
        xs = [(ts - t0, max(d, 1e-3)) for ts, d in spans]
        end = max(end, max(s + d for s, d in xs))
        total += len(xs)
        ax.broken_barh(xs, (row[tid] - 0.4, 0.8), facecolors=colour.get(key, other), edgecolors="none")

    labels = []
    for pid, tid in threads:
        name = names.get((pid, tid))
        labels.append(name if name else f"tid {tid}")
    ax.set_yticks(range(len(threads)))
    ax.set_yticklabels(labels)
    ax.set_ylim(-0.6, len(threads) - 0.4)
    ax.invert_yaxis()
    ax.set_xlim(0, end * 1.01 if end > 0 else 1)
    ax.set_xlabel("time since the first task (µs)")
    ax.grid(axis="x", alpha=0.3)
    title = args.title or args.trace
    ax.set_title(f"{title} — {total} tasks on {len(threads)} threads")

    handles = [mpatches.Patch(color=colour[k], label=k) for k in ranked[:MAX_LEGEND]]
    if len(ranked) > MAX_LEGEND:
        handles.append(mpatches.Patch(color=other, label=f"{len(ranked) - MAX_LEGEND} more"))
    ax.legend(handles=handles, title="category" if args.color_by == "cat" else "task",
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    fig.tight_layout()

    out = args.out
    if not out:
        base = args.trace if args.trace != "-" else "trace.json"
        out = (base[:-5] if base.endswith(".json") else base) + ".png"
    fig.savefig(out, dpi=110)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
