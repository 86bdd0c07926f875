#!/usr/bin/env python3
"""Draws docs/img/horizon_curve.svg from the committed experiment tables (no dependencies).

For each horizon (0.4, 1.2, 2.0 s) it reads docs/experiments/<dir>/tables.json, written by
`gazenav experiment`, and plots Gaze2Nav's ADE relative to ViNT's on the same split seed
(paired): one dot per seed and protocol, the mean as a line. Also prints the numbers.

    python3 docs/experiments/horizon_curve.py
"""
import json
import os

ROOT = os.path.dirname(os.path.abspath(__file__))
RUNS = [(0.4, "paper-protocol-0.4s"), (1.2, "paper-protocol-1.2s"), (2.0, "paper-protocol-2.0s")]
SERIES = [("paper", "#1f77b4", "Gaze2Nav, paper protocol (recorded masks)"),
          ("deployment", "#d62728", "Gaze2Nav, deployment (predicted gaze)")]


def rel_per_seed(tables, protocol):
    rows = {(r["name"], r["protocol"]): r for r in tables["rows"]}
    v, g = rows[("vint", "none")], rows[("gaze2nav", protocol)]
    vs = dict(zip(v["seeds"], v["ade_per_seed"]))
    return {s: 100.0 * (a - vs[s]) / vs[s] for s, a in zip(g["seeds"], g["ade_per_seed"]) if s in vs}


def main():
    data = []
    for h, d in RUNS:
        p = os.path.join(ROOT, d, "tables.json")
        if not os.path.exists(p):
            continue
        t = json.load(open(p))
        rows = {(r["name"], r["protocol"]): r for r in t["rows"]}
        data.append((h, {k: rel_per_seed(t, k) for k, _, _ in SERIES},
                     rows[("vint", "none")]["ade"]["mean"]))
    W, H, L, R, T, B = 560, 330, 60, 20, 20, 80
    ys = [v for _, s, _ in data for k in s for v in s[k].values()] + [0.0]
    lo, hi = min(ys) - 2, max(ys) + 2
    X = lambda h: L + (h - 0.2) / 2.0 * (W - L - R)
    Y = lambda v: T + (hi - v) / (hi - lo) * (H - T - B)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<line x1="{L}" y1="{Y(0)}" x2="{W-R}" y2="{Y(0)}" stroke="#888" stroke-dasharray="4 3"/>',
           f'<line x1="{L}" y1="{T}" x2="{L}" y2="{H-B}" stroke="black"/>',
           f'<line x1="{L}" y1="{H-B}" x2="{W-R}" y2="{H-B}" stroke="black"/>']
    step = 5 if hi - lo > 12 else 2
    v = int(lo // step) * step
    while v <= hi:
        if v >= lo:
            out.append(f'<text x="{L-6}" y="{Y(v)+4}" text-anchor="end">{v:+d} %</text>')
        v += step
    for h, _, vint in data:
        out.append(f'<text x="{X(h)}" y="{H-B+16}" text-anchor="middle">{h} s</text>')
        out.append(f'<text x="{X(h)}" y="{H-B+30}" text-anchor="middle" fill="#555">ViNT {vint:.3f} m</text>')
    out.append(f'<text x="{(L+W-R)/2}" y="{H-B+46}" text-anchor="middle">prediction horizon (k = 2 waypoints)</text>')
    out.append(f'<text x="14" y="{(T+H-B)/2}" transform="rotate(-90 14 {(T+H-B)/2})" text-anchor="middle">ADE vs ViNT, same seed</text>')
    for i, (k, colour, label) in enumerate(SERIES):
        dx = -6 if i == 0 else 6
        pts = []
        for h, s, _ in data:
            vals = list(s[k].values())
            for val in vals:
                out.append(f'<circle cx="{X(h)+dx}" cy="{Y(val)}" r="3" fill="{colour}" fill-opacity="0.5"/>')
            pts.append((X(h) + dx, Y(sum(vals) / len(vals))))
        out.append('<polyline fill="none" stroke="{}" stroke-width="2" points="{}"/>'.format(
            colour, " ".join(f"{x},{y}" for x, y in pts)))
        lx = L + 10 + i * 250
        out.append(f'<line x1="{lx}" y1="{H-12}" x2="{lx+18}" y2="{H-12}" stroke="{colour}" stroke-width="2"/>')
        out.append(f'<text x="{lx+22}" y="{H-8}">{label}</text>')
    out.append("</svg>")
    img = os.path.join(ROOT, "..", "img", "horizon_curve.svg")
    open(img, "w").write("\n".join(out) + "\n")
    for h, s, vint in data:
        for k, _, _ in SERIES:
            vals = [s[k][x] for x in sorted(s[k])]
            m = sum(vals) / len(vals)
            print(f"{h} s {k:10s} seeds {sorted(s[k])}: " + " ".join(f"{v:+.1f}" for v in vals) + f"  mean {m:+.1f} %  (ViNT {vint:.4f} m)")


if __name__ == "__main__":
    main()
