#!/usr/bin/python3
"""The regime map of a small DEM ensemble and of a model, computed and plotted from Python:
the ratcheting rate dγ/dN per load amplitude Δσ and the regime each side shows, by the same
rules (docs/calibration.md §5), as a report's regime map draws it.

Sample runs (Debian's interpreter; the module from the build tree, or installed):
  PYTHONPATH=build/release/python /usr/bin/python3 examples/python/regime_map.py -o map.png
  PYTHONPATH=build/release/python /usr/bin/python3 examples/python/regime_map.py \\
      --scene examples/quick_quasistatic.toml --seeds 1,2,3 --cycles 40 -o map.png

1. the scene (default: examples/quick_biaxial.toml, 100 disks) is swept over the amplitudes
   on one sample per seed (shakedown.sweep: the runs of `shakedown dem sweep --seeds`);
2. shakedown.dem_regimes classifies every run and forms the verdict per amplitude over the
   samples: the mean tail rate, its smallest and largest sample, the majority regime;
3. the model (default: examples/model_10_surfaces.toml, in the scene's reduced units) runs
   along the same DEM path at 30 amplitudes and is classified by the DEM's rules
   (shakedown.model_rates);
4. both are drawn with matplotlib (Agg: no display needed): points with bars for the DEM,
   a line with regime-coloured markers for the model.
"""
import argparse
import os
import tempfile

import matplotlib
import numpy as np

matplotlib.use("Agg")  # headless: no display needed
import matplotlib.pyplot as plt  # noqa: E402

import shakedown  # noqa: E402

EXAMPLES = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COLOURS = {"viscous shakedown": "tab:green", "plastic shakedown": "tab:blue",
           "ratcheting": "tab:orange", "incremental collapse": "tab:red"}


def numbers(text, kind=float):
    return [kind(x) for x in text.split(",")]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", default=os.path.join(EXAMPLES, "quick_biaxial.toml"))
    parser.add_argument("--model", default=os.path.join(EXAMPLES, "model_10_surfaces.toml"))
    parser.add_argument("--amplitudes", type=numbers, default=[0.01, 0.1, 0.3])
    parser.add_argument("--seeds", type=lambda t: numbers(t, int), default=[1, 2])
    parser.add_argument("--cycles", type=int, default=6, help="cycles per DEM run")
    parser.add_argument("--runs", help="folder of the DEM runs (default: a temporary one)")
    parser.add_argument("-o", "--output", default="regime_map.png")
    args = parser.parse_args()

    # 1. The ensemble: one sample per seed, every amplitude on each.
    scene = shakedown.read_scene(args.scene, {"loading.cycles": args.cycles,
                                              "output.snapshot_every_cycles": 0})
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.runs or os.path.join(scratch, "sweep")
        sweep = shakedown.sweep(scene, args.amplitudes, folder, seeds=args.seeds)
        # 2. The DEM's verdict per amplitude over the samples.
        dem = shakedown.dem_regimes(sweep["finished"])
    verdicts = dem["amplitudes"]

    # 3. The model along the same path, classified by the DEM's rules.
    model = shakedown.read_model(args.model)
    grid = np.geomspace(min(args.amplitudes) / 3, max(args.amplitudes) * 2, 30)
    curve = shakedown.model_rates(model, scene.p0, scene.period, max(args.cycles, 3), grid)

    # 4. The map.
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(curve["amplitude"], curve["rate"], color="0.4", lw=1, label=f"model: {model.name}")
    for a, rate, regime in zip(curve["amplitude"], curve["rate"], curve["regime"]):
        if regime is not None:
            ax.plot(a, rate, "s", ms=4, color=COLOURS[regime], mfc="none")
    mean = verdicts["rate_mean"]
    bars = np.vstack([mean - verdicts["rate_min"], verdicts["rate_max"] - mean])
    for k, a in enumerate(verdicts["amplitude"]):
        ax.errorbar(a, mean[k], yerr=bars[:, k:k + 1], fmt="o", ms=7, capsize=3,
                    color=COLOURS[verdicts["regime"][k]])
    for name, colour in COLOURS.items():
        ax.plot([], [], "o", color=colour, label=name)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1e-7)  # rates of either sign and exact zeros
    decades = [10.0 ** k for k in range(-6, 0, 2)]
    ax.set_yticks([-d for d in decades[::-1]] + [0.0] + decades)
    ax.set_xlabel("load amplitude Δσ [1]")
    ax.set_ylabel("ratcheting rate dγ/dN, last third [1]")
    ax.set_title(f"{len(args.seeds)} samples of {scene.grain_count} disks, {args.cycles} cycles"
                 " (points: DEM mean, bars: min–max; squares: model)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(f"regime_map: wrote {args.output} ({len(verdicts['amplitude'])} amplitudes × "
          f"{len(args.seeds)} samples; DEM regimes: {', '.join(verdicts['regime'])}; "
          f"model at {len(grid)} amplitudes)")


if __name__ == "__main__":
    main()
