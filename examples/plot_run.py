#!/usr/bin/python3
"""Plots one DEM run with matplotlib: the permanent deviatoric strain γ_N against the cycle
N, and the stress–strain loop (q against γ) of its last cycle, titled with the regime and
the verdict a report gives it. Reads the run file with h5py and the report with json only:
no shakedown code, so the same lines work in a notebook.

Sample runs (Debian's interpreter, which has python3-h5py and python3-matplotlib):
  /usr/bin/python3 examples/plot_run.py demo/dem/seed_1/dem_amp_0.1.h5 demo/report.json -o run.png
  /usr/bin/python3 examples/plot_run.py run.h5 -o run.png          # without a report

1. /cycles (one dataset per column: cycle, gamma, …) gives γ_N;
2. /history (t, q, gamma, …) sampled output.samples_per_cycle times per cycle, and the
   period t0 from /meta, give the loop of the last cycle, t in [(N−1) t0, N t0];
3. report.json gives the answer (its verdict) and the run's regime from the DEM's rules
   (dem_limits.classifications, matched by file name), if the report holds the run.
"""
import argparse
import json
import os

import h5py
import matplotlib

matplotlib.use("Agg")  # headless: no display needed
import matplotlib.pyplot as plt  # noqa: E402


def read_run(path):
    with h5py.File(path, "r") as f:
        meta = dict(f["meta"].attrs)
        cycles = {k: f["cycles"][k][()].ravel() for k in ("cycle", "gamma")}
        history = {k: f["history"][k][()].ravel() for k in ("t", "q", "gamma")}
    return meta, cycles, history


def regime_in_report(report, run_path):
    """The run's classification and the report's verdict (None where the report lacks them)."""
    def tail(path):  # "seed_1/dem_amp_0.1.h5": the report names runs by absolute path
        path = os.path.abspath(path)
        return os.path.join(os.path.basename(os.path.dirname(path)), os.path.basename(path))

    regime = None
    for c in report.get("dem_limits", {}).get("classifications", []):
        if tail(c.get("file", "")) == tail(run_path):
            regime = c.get("regime")
    verdict = report.get("answer", {}).get("verdict")
    return regime, verdict


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", help="a DEM run file (dem run, dem sweep, calibrate)")
    parser.add_argument("report", nargs="?", help="a report.json (fit, calibrate)")
    parser.add_argument("-o", "--output", default="run.png", help="PNG to write (default run.png)")
    a = parser.parse_args()

    meta, cycles, history = read_run(a.run)
    if len(cycles["cycle"]) == 0:
        raise SystemExit(f"plot_run: {a.run} has no complete cycle")
    period = float(meta["period"])
    last = int(cycles["cycle"][-1])
    t = history["t"]
    in_last = (t >= (last - 1) * period) & (t <= last * period)

    title = f"{os.path.basename(a.run)}: Δσ = {float(meta['amplitude']):g}, {meta['status']}"
    if a.report:
        with open(a.report) as f:
            regime, verdict = regime_in_report(json.load(f), a.run)
        if regime:
            title += f"\nDEM regime: {regime}"
        if verdict:
            title += f"\nreport: {verdict.split(':')[0]}"

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    left.plot(cycles["cycle"], cycles["gamma"], "o-", ms=3)
    left.set_xlabel("cycle N")
    left.set_ylabel("permanent deviatoric strain γ_N [1]")
    left.grid(alpha=0.3)
    right.plot(history["gamma"][in_last], history["q"][in_last], "-")
    right.set_xlabel("deviatoric strain γ [1]")
    right.set_ylabel(f"deviatoric stress q [{meta['stress_unit']}]")
    right.set_title(f"loop of cycle {last}", fontsize=10)
    right.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    partial = a.output + ".partial.png"  # written whole, then renamed (like shakedown's outputs)
    fig.savefig(partial, dpi=100)
    os.replace(partial, a.output)
    print(f"plot_run: wrote {a.output} ({len(cycles['cycle'])} cycles, "
          f"{int(in_last.sum())} points in the loop)")


if __name__ == "__main__":
    main()
