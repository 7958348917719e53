#!/usr/bin/env python3
"""Checks the contents of a report folder written by `shakedown demo` / `shakedown fit`.

Usage: scripts/check_report.py REPORT_DIR
Fails (exit 1, a line per problem) unless report.md, report.html and report.json exist,
report.json holds a finite fit misfit, a value for every fitted parameter, a DEM regime
for every run and the limits from both sides, every plot it names exists as a non-empty
SVG with axis labels, and report.html inlines SVG figures.
"""
import json
import math
import re
import os
import sys


def main(folder):
    problems = []
    for name in ("report.md", "report.html", "report.json", "model.toml"):
        path = os.path.join(folder, name)
        if not os.path.isfile(path) or os.path.getsize(path) == 0:
            problems.append(f"{path} is missing or empty")
    if problems:
        return problems
    report = json.load(open(os.path.join(folder, "report.json")))
    fit = report.get("fit")
    if not fit:
        problems.append("report.json has no fit")
    else:
        misfit = fit.get("misfit")
        if not isinstance(misfit, (int, float)) or not math.isfinite(misfit):
            problems.append(f"fit misfit is {misfit!r}")
        params = fit.get("parameters") or report.get("parameters")
        if not params:
            problems.append("report.json has no parameters")
        for p in params or []:
            v = p.get("value")
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                problems.append(f"parameter {p.get('name')} has value {v!r}")
            if p.get("fitted") and not (p["lower"] <= v <= p["upper"]):
                problems.append(f"fitted parameter {p['name']} = {v} is outside its bounds")
    runs = report.get("runs")
    if not runs:
        problems.append("report.json has no DEM runs")
    dem = report.get("dem_limits") or {}
    classified = dem.get("classifications") or []
    if len(classified) != len(runs or []):
        problems.append(f"{len(classified)} DEM classifications for {len(runs or [])} runs")
    for c in classified:
        if not c.get("regime"):
            problems.append(f"DEM run {c.get('file')} has no regime")
    if not dem.get("limits"):
        problems.append("report.json has no DEM limit intervals")
    model = report.get("model_limits") or {}
    if not model.get("best") or not model.get("percentiles"):
        problems.append("report.json has no model limits with percentiles")
    svgs = [f for f in os.listdir(folder) if f.endswith(".svg")]
    if len(svgs) < 4:
        problems.append(f"only {len(svgs)} SVG plots in {folder}")
    for f in svgs:
        body = open(os.path.join(folder, f), encoding="utf-8", errors="replace").read()
        # gnuplot writes each label as a <text> element; the axis labels carry "[unit]".
        texts = re.findall(r"<text[^>]*>(.*?)</text>", body, flags=re.S)
        labelled = [t for t in texts if re.search(r"\[[^\]]+\]", t)]
        if "<svg" not in body or len(labelled) < 2:
            problems.append(f"{f} is not an SVG with two unit-labelled axes")
    html = open(os.path.join(folder, "report.html"), encoding="utf-8").read()
    if html.count("<svg") < len(svgs):
        problems.append(f"report.html inlines {html.count('<svg')} SVGs, the folder has {len(svgs)}")
    md = open(os.path.join(folder, "report.md"), encoding="utf-8").read()
    for heading in ("## DEM runs", "## Fit", "Parameters"):
        if heading not in md:
            problems.append(f"report.md has no '{heading}'")
    return problems


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    found = main(sys.argv[1])
    for p in found:
        print("check_report:", p)
    if found:
        sys.exit(1)
    print(f"check_report: {sys.argv[1]} is complete")
