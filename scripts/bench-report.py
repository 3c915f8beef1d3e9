#!/usr/bin/env python3
"""Turns the Google Benchmark JSON files of one scripts/bench run into report.html.

Each benchmark program is one section: a table of every run (time per iteration and the
counters the benchmark set, e.g. items/s, error figures, ratios to a baseline) and a bar chart
of real time per benchmark (log scale), so a glance shows where the time goes. Counters whose
name ends in "_ratio" are also charted: they are the figures the project's goals are set in.
"""
import html
import json
import math
import pathlib
import sys


def svg_bars(rows, value_key, unit, log=True):
    rows = [r for r in rows if isinstance(r.get(value_key), (int, float)) and r[value_key] > 0]
    if not rows:
        return ""
    bar_h, gap, label_w, width = 16, 4, 360, 760
    height = len(rows) * (bar_h + gap) + 20
    vals = [r[value_key] for r in rows]
    lo = min(vals) if log else 0.0
    hi = max(vals)

    def scale(v):
        if log:
            span = math.log10(hi) - math.log10(lo) if hi > lo else 1.0
            return 20 + (math.log10(v) - math.log10(lo)) / span * (width - label_w - 120)
        return 20 + v / hi * (width - label_w - 120) if hi > 0 else 20

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="11">']
    for i, r in enumerate(rows):
        y = i * (bar_h + gap) + 10
        w = scale(r[value_key])
        out.append(f'<text x="{label_w - 6}" y="{y + 12}" text-anchor="end">'
                   f'{html.escape(r["name"][:60])}</text>')
        out.append(f'<rect x="{label_w}" y="{y}" width="{w:.1f}" height="{bar_h}" fill="#4a7bd0"/>')
        out.append(f'<text x="{label_w + w + 4:.1f}" y="{y + 12}">{r[value_key]:.4g} {unit}</text>')
    out.append("</svg>")
    return "\n".join(out)


def main():
    out_dir = pathlib.Path(sys.argv[1])
    sections = []
    for path in sorted(out_dir.glob("*.json")):
        if path.name == "summary.json":
            continue
        text = path.read_text().strip()
        if not text:
            # Google Benchmark writes nothing when the filter matched no benchmark.
            sections.append(f"<h2>{html.escape(path.stem)}</h2><p>no runs (the filter matched "
                            "no benchmark of this program)</p>")
            continue
        data = json.loads(text)
        rows = [b for b in data.get("benchmarks", []) if b.get("run_type") != "aggregate"]
        keys = []
        for b in rows:
            for k, v in b.items():
                if isinstance(v, (int, float)) and k not in keys and k not in (
                        "family_index", "per_family_instance_index", "repetitions",
                        "repetition_index", "threads", "iterations"):
                    keys.append(k)
        head = "".join(f"<th>{html.escape(k)}</th>" for k in ["name"] + keys)
        body = []
        for b in rows:
            cells = [f"<td>{html.escape(b['name'])}</td>"]
            for k in keys:
                v = b.get(k)
                cells.append(f"<td>{v:.4g}</td>" if isinstance(v, (int, float)) else "<td></td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        unit = rows[0].get("time_unit", "ns") if rows else "ns"
        charts = [f"<h3>real time per iteration ({unit}, log scale)</h3>",
                  svg_bars(rows, "real_time", unit)]
        for k in keys:
            if k.endswith("_ratio"):
                charts += [f"<h3>{html.escape(k)}</h3>", svg_bars(rows, k, "", log=False)]
        ctx = data.get("context", {})
        sections.append(
            f"<h2>{html.escape(path.stem)}</h2><p>{html.escape(ctx.get('date', ''))}, "
            f"{ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, "
            f"library build {html.escape(str(ctx.get('library_build_type', '?')))}</p>"
            f"<table><tr>{head}</tr>{''.join(body)}</table>{''.join(charts)}")
    page = ("<!doctype html><meta charset='utf-8'><title>Sea of Images benchmarks</title>"
            "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:2px 6px;font-size:12px;text-align:right}"
            "td:first-child{text-align:left}</style><h1>Sea of Images benchmarks</h1>"
            + "".join(sections))
    (out_dir / "report.html").write_text(page)


if __name__ == "__main__":
    main()
