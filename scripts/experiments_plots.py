#!/usr/bin/env python3
"""SVG plots for docs/results.md, from the outputs of scripts/experiments.sh (stdlib only).

  experiments_plots.py WORK_DIR OUT_DIR FRAMES

Writes OUT_DIR/per_frame_error.svg (per-frame maximum vertex error of every method, the
first FRAMES generalisation test frames, i.e. the first test subject: `splatcast eval
--per-frame`) and OUT_DIR/sweeps.svg (MVE against
alpha and against lambda, oracle and honest prior, from the sweep tables).
"""
import csv
import math
import os
import re
import sys

COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"]


def polyline(points, color, width=1.0):
    pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in points)
    return f"<polyline fill='none' stroke='{color}' stroke-width='{width}' points='{pts}'/>"


def frame_plot(path, out, frames):
    with open(path) as f:
        rows = list(csv.reader(f))
    labels, data = rows[0][1:], [[float(v) for v in r[1:]] for r in rows[1:frames + 1]]
    n = len(data)
    w, h, left, bottom = 900, 300, 50, 40
    ymax = max(max(r) for r in data) * 1.05
    s = [f"<svg xmlns='http://www.w3.org/2000/svg' width='{w + left + 10}' height='{h + bottom + 30}' "
         "font-family='sans-serif' font-size='11'>",
         f"<text x='{left}' y='14'>Per-frame maximum vertex error (mm), subject generalisation, "
         f"the first test subject's {n} frames</text>",
         f"<rect x='{left}' y='20' width='{w}' height='{h}' fill='white' stroke='#ccc'/>"]
    for k in range(0, 6):
        yv = ymax * k / 5
        y = 20 + h - yv / ymax * h
        s.append(f"<text x='{left - 5}' y='{y + 4:.1f}' text-anchor='end'>{yv:.1f}</text>")
    for i, label in enumerate(labels):
        pts = [(left + t * w / max(1, n - 1), 20 + h - r[i] / ymax * h) for t, r in enumerate(data)]
        s.append(polyline(pts, COLORS[i % len(COLORS)], 0.7))
        s.append(f"<text x='{left + 150 * i}' y='{h + 40}' fill='{COLORS[i % len(COLORS)]}'>{label}</text>")
    s.append("</svg>\n")
    open(out, "w").write("\n".join(s))


def sweep_rows(path, pattern):
    """[(x, MVE)] from a sweep table whose first cell matches `pattern` (x = group 1)."""
    out = []
    for line in open(path):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        m = re.search(pattern, cells[0])
        if m:
            out.append((float(m.group(1)), float(cells[1])))
    return out


def sweep_plot(work, out):
    panels = [
        ("MVE (mm) against alpha (Eq. 2's 1/T convention; lambda = 1)", "alpha", [
            ("RR", sweep_rows(f"{work}/alpha.md", r"^RR, alpha=([0-9.e-]+)")),
            ("RR+ER, oracle prior", sweep_rows(f"{work}/alpha.md", r"^RR\+ER, alpha=([0-9.e-]+)")),
            ("RR+ER, honest prior", sweep_rows(f"{work}/alpha_perf.md", r"^RR\+ER, alpha=([0-9.e-]+)")),
        ]),
        ("MVE (mm) against lambda (alpha = 0.1)", "lambda", [
            ("RR+ER, oracle prior", sweep_rows(f"{work}/lambda.md", r"lambda=([0-9.e-]+)")),
            ("RR+ER, honest prior", sweep_rows(f"{work}/lambda_perf.md", r"lambda=([0-9.e-]+)")),
        ]),
    ]
    pw, ph, left, top = 400, 240, 50, 30
    s = [f"<svg xmlns='http://www.w3.org/2000/svg' width='{2 * (pw + left + 20)}' height='{ph + top + 90}' "
         "font-family='sans-serif' font-size='11'>"]
    for p, (title, xname, series) in enumerate(panels):
        ox = p * (pw + left + 20) + left
        xs = [x for _, pts in series for x, _ in pts]
        ys = [y for _, pts in series for _, y in pts]
        lx0, lx1 = math.log10(min(xs)), math.log10(max(xs))
        y0, y1 = 0.0, max(ys) * 1.1
        def px(x):
            return ox + (math.log10(x) - lx0) / (lx1 - lx0) * pw
        def py(y):
            return top + ph - (y - y0) / (y1 - y0) * ph
        s.append(f"<text x='{ox}' y='{top - 10}'>{title}</text>")
        s.append(f"<rect x='{ox}' y='{top}' width='{pw}' height='{ph}' fill='white' stroke='#ccc'/>")
        for x in sorted(set(xs)):
            s.append(f"<text x='{px(x):.1f}' y='{top + ph + 14}' text-anchor='middle'>{x:g}</text>")
        s.append(f"<text x='{ox + pw / 2}' y='{top + ph + 28}' text-anchor='middle'>{xname} (log scale)</text>")
        for k in range(0, 6):
            yv = y0 + (y1 - y0) * k / 5
            s.append(f"<text x='{ox - 5}' y='{py(yv) + 4:.1f}' text-anchor='end'>{yv:.1f}</text>")
        for i, (label, pts) in enumerate(series):
            pts = sorted(pts)
            c = COLORS[i % len(COLORS)]
            s.append(polyline([(px(x), py(y)) for x, y in pts], c, 1.5))
            for x, y in pts:
                s.append(f"<circle cx='{px(x):.1f}' cy='{py(y):.1f}' r='2.5' fill='{c}'/>")
            s.append(f"<text x='{ox}' y='{top + ph + 46 + 14 * i}' fill='{c}'>{label}</text>")
    s.append("</svg>\n")
    open(out, "w").write("\n".join(s))


def main():
    work, out, frames = sys.argv[1], sys.argv[2], int(sys.argv[3])
    os.makedirs(out, exist_ok=True)
    frame_plot(f"{work}/general_per_frame.csv", f"{out}/per_frame_error.svg", frames)
    sweep_plot(work, f"{out}/sweeps.svg")


if __name__ == "__main__":
    main()
