#!/usr/bin/env python3
"""Checks the contents of a report folder written by `shakedown calibrate` / `shakedown fit`, or
by `shakedown dem report` / `dem sweep --report` (a DEM sweep's report: see sweep_main).

Usage: scripts/check_report.py [--screenshot PNG] REPORT_DIR
For a calibration report, fails (exit 1, a line per problem) unless report.md, report.html,
report.json and model.toml exist, report.json holds a finite fit misfit, a value for every
fitted parameter, a DEM regime for every run and the limits from both sides, every plot it
names exists as a non-empty SVG with axis labels, report.html inlines SVG figures, and the
report answers first: its first section is "The answer" with the verdict (AGREE, DO NOT AGREE
or UNDECIDED), the onsets from both sides and the regime map, and report.json's "answer"
(verdict, onsets, each compared) comes before the tables; with validation runs, the answer
judges them against their noise: report.json's answer.validation holds the decision (and,
judged, T = V/F and D = V − F), and the first section says the same ("T = V/F = …",
"D = V − F = …" to its printed digits, and the decision in capitals); with a reference sweep
(answer.reference), the first section holds its table with both sides' estimates.
For a sweep report (report.json's kind "dem sweep report"): the answer first with the three
onsets (each with its estimate or bound, in report.md's first table) and the onsets figure,
and every figure report.json lists — the onsets, γ_N, the rate against γ, Λ against Δσ and
n_s at least — an SVG with unit-labelled axes, inlined in report.html.

With --screenshot, report.html is also opened in headless Chromium (Debian's `chromium`)
at 1280 × 1000 (a first screen) and the screenshot is saved as PNG and checked not to
be blank: at least 3 % of its pixels not white and 50 distinct colours (text, tables and
the regime map's colours). Needs python3-pil.
"""
import json
import math
import re
import os
import sys


def svg_problems(folder, names, categorical=()):
    """Each SVG named is non-empty with two unit-labelled axes (one for those `categorical`,
    whose y axis names categories), and report.html inlines them."""
    problems = []
    for f in names:
        path = os.path.join(folder, f)
        if not os.path.isfile(path):
            problems.append(f"{f} is missing")
            continue
        body = open(path, encoding="utf-8", errors="replace").read()
        # gnuplot writes each label as a <text> element; the axis labels carry "[unit]".
        texts = re.findall(r"<text[^>]*>(.*?)</text>", body, flags=re.S)
        labelled = [t for t in texts if re.search(r"\[[^\]]+\]", t)]
        axes = 1 if f in categorical else 2
        if "<svg" not in body or len(labelled) < axes:
            problems.append(f"{f} is not an SVG with {axes} unit-labelled axes")
    html = open(os.path.join(folder, "report.html"), encoding="utf-8").read()
    if html.count("<svg") < len(names):
        problems.append(f"report.html inlines {html.count('<svg')} SVGs, the report has {len(names)}")
    return problems


def sweep_main(folder, report):
    """A DEM sweep's report: the answer first (the three onsets, each an estimate or a bound,
    and the onsets figure), every figure report.json lists drawn and inlined, and the views
    a granular-physics reader expects among them."""
    problems = []
    keys = list(report.keys())
    if "answer" not in keys or keys.index("answer") > keys.index("runs"):
        problems.append("report.json has no 'answer' before its runs")
        return problems
    onsets = report["answer"].get("onsets") or []
    if [o.get("name") for o in onsets] != ["plastic shakedown", "ratcheting", "incremental collapse"]:
        problems.append("report.json's answer lacks the three onsets")
    for o in onsets:
        e = o.get("estimate") or {}
        if e.get("placement") not in ("estimated", "above", "below", "between", "not placed"):
            problems.append(f"the onset of {o.get('name')} has no placement")
        if e.get("placement") == "estimated" and not (e["low"] <= e["median"] <= e["high"]):
            problems.append(f"the onset of {o.get('name')}: Δσ₅₀ outside its interval")
    if not report.get("runs") or any(r.get("regime") is None and r.get("complete") for r in report["runs"]):
        problems.append("report.json has runs without a regime")
    figures = [f["image"] for f in report.get("figures") or []]
    for wanted in ("onsets.svg", "gamma_N.svg", "rate_vs_gamma.svg", "Lambda.svg",
                   "sliding_fraction.svg"):
        if wanted not in figures:
            problems.append(f"report.json lists no {wanted}")
    # The onsets figure's y axis is the regime, a category.
    problems += svg_problems(folder, figures, categorical=("onsets.svg",))
    md = open(os.path.join(folder, "report.md"), encoding="utf-8").read()
    sections = re.split(r"^## ", md, flags=re.M)
    if len(sections) < 2 or not sections[1].startswith("The answer"):
        problems.append("report.md's first section is not 'The answer'")
    else:
        answer = sections[1]
        for o in onsets:
            if not re.search(r"^\| " + re.escape(o["name"]) + r" \| " +
                             re.escape(o["estimate"]["text"]) + r" \|", answer, flags=re.M):
                problems.append(f"the answer has no row for the onset of {o['name']} with its estimate")
        if "](onsets.svg)" not in answer:
            problems.append("the answer does not show the onsets figure")
    return problems


def main(folder):
    problems = []
    for name in ("report.md", "report.html", "report.json"):
        path = os.path.join(folder, name)
        if not os.path.isfile(path) or os.path.getsize(path) == 0:
            problems.append(f"{path} is missing or empty")
    if problems:
        return problems
    report = json.load(open(os.path.join(folder, "report.json")))
    if report.get("kind") == "dem sweep report":
        return sweep_main(folder, report)
    path = os.path.join(folder, "model.toml")
    if not os.path.isfile(path) or os.path.getsize(path) == 0:
        return [f"{path} is missing or empty"]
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
    problems += svg_problems(folder, svgs)
    md = open(os.path.join(folder, "report.md"), encoding="utf-8").read()
    for heading in ("## DEM runs", "## Fit", "Parameters"):
        if heading not in md:
            problems.append(f"report.md has no '{heading}'")
    problems += answer_first(md, report)
    return problems


def answer_first(md, report):
    """The report's first section is the answer: onsets from both sides and the regime map."""
    problems = []
    sections = re.split(r"^## ", md, flags=re.M)
    if len(sections) < 2 or not sections[1].startswith("The answer"):
        first = sections[1].splitlines()[0] if len(sections) > 1 else "none"
        return [f"report.md's first section is '{first}', not 'The answer'"]
    answer = sections[1]
    for onset in ("plastic shakedown", "ratcheting", "incremental collapse"):
        if not re.search(r"^\| " + onset + r" \|", answer, flags=re.M):
            problems.append(f"the answer has no row for the onset of {onset}")
    if "](regime_map.svg)" not in answer:
        problems.append("the answer does not show the regime map")
    headline = re.search(r"\*\*(AGREE|DO NOT AGREE|UNDECIDED)\b", answer)
    if not headline:
        problems.append("the answer does not say whether the two sides agree")
    keys = list(report.keys())
    if "answer" not in keys or keys.index("answer") > keys.index("runs"):
        problems.append("report.json has no 'answer' before its tables")
    else:
        a = report["answer"]
        if not a.get("verdict") or len(a.get("onsets") or []) != 3:
            problems.append("report.json's answer lacks the verdict or the three onsets")
        for o in a.get("onsets") or []:
            if not (o.get("dem") and o["dem"].get("low") is not None):
                problems.append(f"report.json's answer has no DEM interval for {o.get('name')}")
            if not o.get("model"):
                problems.append(f"report.json's answer has no model limit for {o.get('name')}")
            if (o.get("comparison") or {}).get("agreement") not in (
                    "inside", "outside", "within bound", "beyond bound", "undecided"):
                problems.append(f"report.json's answer does not compare the onset of {o.get('name')}")
        # The headline is report.json's, and its counts add up to the onsets compared.
        if a.get("agreement") is not None:
            if headline and headline.group(1) != a["agreement"]:
                problems.append(f"the answer says {headline.group(1)}, report.json's answer "
                                f"{a['agreement']}")
            counts = [a.get("onsets_" + k) for k in ("inside", "within_bound", "disagreeing",
                                                     "undecided")]
            if any(not isinstance(c, int) for c in counts) or sum(counts) != a.get(
                    "onsets_compared"):
                problems.append(f"report.json's answer counts {counts} do not add up to "
                                f"onsets_compared = {a.get('onsets_compared')}")
        if any(r.get("role") == "validation" for r in report.get("runs") or []):
            problems += validation_problems(answer, report)
        if a.get("reference") is not None:
            problems += reference_problems(answer, a["reference"])
    return problems


def reference_problems(answer, reference):
    """With a reference sweep (demo.reference_limits): its table in the first section, each
    onset's relation one of the allowed words and each side's text in the table."""
    problems = []
    if "Against a larger sweep" not in answer:
        problems.append("report.json has answer.reference, the answer no table against it")
    for row in reference.get("onsets") or []:
        if row.get("relation") not in ("inside the reference's", "contains the reference's",
                                       "overlaps it", "disjoint", "—"):
            problems.append(f"answer.reference: {row.get('onset')}: relation "
                            f"{row.get('relation')!r}")
        for side in ("here", "reference"):
            text = (row.get(side) or {}).get("text")
            if text and text not in answer:
                problems.append(f"answer.reference: {row.get('onset')}: the {side} estimate "
                                f"{text!r} is not in the answer")
    return problems


def validation_problems(answer, report):
    """With validation runs, the answer's sentence on the validation misfit against its noise:
    the decision, T and D of report.json's answer.validation, in the first section too."""
    v = report["answer"].get("validation")
    if not isinstance(v, dict) or v.get("decision") not in ("pass", "fail", "undecided",
                                                            "not judged"):
        return ["report.json's answer has no validation verdict (answer.validation.decision)"]
    problems = []
    if "Validation against its noise" not in answer:
        problems.append("the answer does not judge the validation misfit against its noise")
    word = v["decision"].upper()
    if not re.search(r": " + word + r"\b", answer):
        problems.append(f"the answer does not give the validation decision {word}")
    if v["decision"] == "not judged":
        if not v.get("reason") or v["reason"] not in answer:
            problems.append("the answer does not say why validation is not judged")
        return problems
    for key, label in (("T", "T = V/F = "), ("D", "D = V − F = ")):
        value = v.get(key)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            problems.append(f"report.json's answer.validation.{key} is {value!r}")
            continue
        m = re.search(re.escape(label) + r"(−?-?[0-9.]+(?:e[-+]?[0-9]+)?)", answer)
        if not m:
            problems.append(f"the answer does not give {label.strip()} …")
        elif abs(float(m.group(1).replace("−", "-")) - value) > 5e-3 * abs(value) + 1e-12:
            problems.append(f"the answer's {label}{m.group(1)} is not report.json's {value}")
    if v["decision"] == "undecided" and not (v.get("samples_needed") or v.get("out_of_reach")):
        problems.append("an undecided validation gives no samples that would decide it")
    return problems


def screenshot(folder, png):
    """Opens report.html in headless Chromium and checks the first screen is not blank."""
    import subprocess
    html = os.path.abspath(os.path.join(folder, "report.html"))
    cmd = ["chromium", "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           "--window-size=1280,1000", f"--screenshot={os.path.abspath(png)}", "file://" + html]
    try:
        subprocess.run(cmd, check=True, timeout=120, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError) as e:
        return [f"chromium could not render {html}: {e} (scripts/install-deps.sh installs it)"]
    if not os.path.isfile(png):
        return [f"chromium wrote no screenshot {png}"]
    from PIL import Image
    image = Image.open(png).convert("RGB")
    pixels = list(image.getdata())
    inked = sum(1 for p in pixels if p != (255, 255, 255)) / len(pixels)
    colours = len(set(pixels))
    if inked < 0.03 or colours < 50:
        return [f"the screenshot {png} looks blank: {inked:.1%} of the pixels not white, "
                f"{colours} colours"]
    print(f"check_report: screenshot {png}: {inked:.1%} of the pixels not white, "
          f"{colours} colours")
    return []


if __name__ == "__main__":
    args = sys.argv[1:]
    png = None
    if len(args) == 3 and args[0] == "--screenshot":
        png, args = args[1], args[2:]
    if len(args) != 1:
        sys.exit(__doc__)
    found = main(args[0])
    if png and not found:
        found = screenshot(args[0], png)
    for p in found:
        print("check_report:", p)
    if found:
        sys.exit(1)
    print(f"check_report: {args[0]} is complete")
