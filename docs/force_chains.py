#!/usr/bin/python3
"""Draws the force-chain network of a run's last ParaView snapshot (output.paraview) as
ParaView would show it — the disks, and the contacts as lines whose width and colour follow
the normal force, sliding contacts dashed — reading the VTU files with VTK's own reader
(python3-vtk9) and drawing with matplotlib (Agg, headless). docs/images/force_chains.png in
docs/guide.md was made with it (the command below); a test draws the test run's snapshot.

  /usr/bin/python3 docs/force_chains.py RUN_paraview/ -o force_chains.png
"""
import argparse
import glob
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import vtk  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402


def read(path):
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    return reader.GetOutput()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", help="a run's <run>_paraview folder")
    parser.add_argument("-o", "--output", default="force_chains.png")
    a = parser.parse_args()
    last = sorted(glob.glob(os.path.join(a.folder, "contacts_*.vtu")))
    if not last:
        raise SystemExit(f"force_chains: no contacts_*.vtu in {a.folder}")
    net = read(last[-1])
    disks = read(last[-1].replace("contacts_", "disks_"))
    xyz = vtk_to_numpy(disks.GetPoints().GetData())
    radius = vtk_to_numpy(disks.GetPointData().GetArray("radius"))
    n = net.GetNumberOfCells()
    ends = np.array([[net.GetCell(k).GetPointId(0), net.GetCell(k).GetPointId(1)]
                     for k in range(n)])
    fn = vtk_to_numpy(net.GetCellData().GetArray("normal_force"))
    sliding = vtk_to_numpy(net.GetCellData().GetArray("sliding")).astype(bool)
    mean = max(fn[fn > 0].mean(), 1e-300)

    fig, ax = plt.subplots(figsize=(7, 6.2))
    ax.add_collection(PatchCollection([Circle(p[:2], r) for p, r in zip(xyz, radius)],
                                      facecolor="0.93", edgecolor="0.75", linewidth=0.3))
    segments = xyz[ends][:, :, :2]
    for mask, style in ((~sliding, "solid"), (sliding, (0, (2, 1)))):
        lines = LineCollection(segments[mask], linewidths=np.minimum(0.3 + 1.2 * fn[mask] / mean, 4.0),
                               linestyles=style, cmap="inferno_r", norm=plt.Normalize(0, 3 * mean))
        lines.set_array(fn[mask])
        ax.add_collection(lines)
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_axis_off()
    cycle = int(os.path.basename(last[-1])[len("contacts_"):-len(".vtu")])
    ax.set_title(f"contact network after cycle {cycle}: {len(radius)} disks, {n} contacts\n"
                 f"({sliding.sum()} sliding, dashed); line width and colour: normal force",
                 fontsize=9)
    fig.colorbar(lines, ax=ax, shrink=0.7, label="normal force f_n")
    fig.tight_layout()
    partial = a.output + ".partial.png"
    fig.savefig(partial, dpi=90)
    os.replace(partial, a.output)
    print(f"force_chains: wrote {a.output} ({len(radius)} disks, {n} contacts)")


if __name__ == "__main__":
    main()
