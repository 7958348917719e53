#!/usr/bin/python3
"""Reads a run's ParaView output back with VTK's own reader (python3-vtk9) and checks it
against the run file's /snapshots (h5py): every snapshot is in both time series at its time,
the disks' centres, radii, velocities, spins and ids, and the contact network's pairs,
normal and tangential forces, force vectors and sliding flags are the stored doubles
exactly (the VTU holds 17 significant digits); and the force vector is f_n n + f_t t with
n the unit vector from contact_j to contact_i and t = n turned +90 degrees (to 1e-12 of
the largest force: the rounding of the decomposition).

  check_paraview.py RUN.h5      (the folder is RUN_paraview/ beside it)
"""
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy


def fail(message):
    print(f"check_paraview: {message}")
    sys.exit(1)


def read_vtu(path):
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    grid = reader.GetOutput()
    if grid is None or grid.GetNumberOfPoints() == 0:
        fail(f"{path}: VTK read no points")
    return grid


def series(pvd_path):
    root = ET.parse(pvd_path).getroot()
    if root.get("type") != "Collection":
        fail(f"{pvd_path}: not a VTK collection")
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def same(name, got, want):
    got, want = np.asarray(got), np.asarray(want)
    if got.shape != want.shape or not np.array_equal(got, want):
        fail(f"{name}: VTU {got.shape} differs from /snapshots {want.shape}")


def main():
    run = sys.argv[1]
    folder = os.path.splitext(run)[0] + "_paraview"
    with h5py.File(run, "r") as f:
        groups = sorted(f["/snapshots"].keys())
        if not groups:
            fail(f"{run} has no snapshots")
        disks = series(os.path.join(folder, "disks.pvd"))
        contacts = series(os.path.join(folder, "contacts.pvd"))
        if len(disks) != len(groups) or len(contacts) != len(groups):
            fail(f"{len(groups)} snapshots, {len(disks)} disks and {len(contacts)} contacts files")
        total_contacts = sliding = 0
        for g, (t_d, disks_file), (t_c, contacts_file) in zip(groups, disks, contacts):
            s = f["/snapshots/" + g]
            t = float(s.attrs["t"])
            if t_d != t or t_c != t:
                fail(f"{g}: timesteps {t_d}, {t_c} in the PVDs, t = {t} in /snapshots")
            x, y = s["x"][()].ravel(), s["y"][()].ravel()
            ids = s["id"][()].ravel()

            grid = read_vtu(os.path.join(folder, disks_file))
            pts = vtk_to_numpy(grid.GetPoints().GetData())
            same(f"{g} centres", pts, np.column_stack([x, y, np.zeros_like(x)]))
            pd = grid.GetPointData()
            same(f"{g} radius", vtk_to_numpy(pd.GetArray("radius")), s["radius"][()].ravel())
            same(f"{g} velocity", vtk_to_numpy(pd.GetArray("velocity")),
                 np.column_stack([s["vx"][()].ravel(), s["vy"][()].ravel(), np.zeros_like(x)]))
            same(f"{g} spin", vtk_to_numpy(pd.GetArray("spin")), s["w"][()].ravel())
            same(f"{g} id", vtk_to_numpy(pd.GetArray("id")), ids)
            if grid.GetNumberOfCells() != len(x) or grid.GetCellType(0) != vtk.VTK_VERTEX:
                fail(f"{g}: the disks are not one vertex cell each")

            net = read_vtu(os.path.join(folder, contacts_file))
            same(f"{g} contact points", vtk_to_numpy(net.GetPoints().GetData()), pts)
            ci, cj = s["contact_i"][()].ravel(), s["contact_j"][()].ravel()
            n = len(ci)
            if net.GetNumberOfCells() != n:
                fail(f"{g}: {net.GetNumberOfCells()} lines for {n} contacts")
            ends = np.array([[net.GetCell(k).GetPointId(0), net.GetCell(k).GetPointId(1)]
                             for k in range(n)], dtype=np.int64).reshape(n, 2)
            if any(net.GetCellType(k) != vtk.VTK_LINE for k in range(n)):
                fail(f"{g}: a contact is not a line cell")
            same(f"{g} contact_i", ids[ends[:, 0]], ci)
            same(f"{g} contact_j", ids[ends[:, 1]], cj)
            cd = net.GetCellData()
            fn, ft = s["contact_fn"][()].ravel(), s["contact_ft"][()].ravel()
            fx, fy = s["contact_fx"][()].ravel(), s["contact_fy"][()].ravel()
            same(f"{g} normal_force", vtk_to_numpy(cd.GetArray("normal_force")), fn)
            same(f"{g} tangential_force", vtk_to_numpy(cd.GetArray("tangential_force")), ft)
            same(f"{g} force", vtk_to_numpy(cd.GetArray("force")),
                 np.column_stack([fx, fy, np.zeros(n)]))
            same(f"{g} sliding", vtk_to_numpy(cd.GetArray("sliding")).astype(np.int64),
                 s["contact_sliding"][()].ravel())
            # The decomposition, from the positions alone.
            rx, ry = x[ends[:, 0]] - x[ends[:, 1]], y[ends[:, 0]] - y[ends[:, 1]]
            dist = np.hypot(rx, ry)
            nx, ny = rx / dist, ry / dist
            scale = max(np.abs(fn).max(), 1e-300)
            err = max(np.abs(fn * nx - ft * ny - fx).max(), np.abs(fn * ny + ft * nx - fy).max())
            if err > 1e-12 * scale:
                fail(f"{g}: force != f_n n + f_t t (off by {err:.3g}, largest f_n {scale:.3g})")
            if not (fn > 0).any():
                fail(f"{g}: no contact pushes (f_n > 0)")
            total_contacts += n
            sliding += int(s["contact_sliding"][()].sum())
    print(f"check_paraview: {len(groups)} snapshots, {total_contacts} contacts ({sliding} "
          f"sliding) read by VTK equal /snapshots")


if __name__ == "__main__":
    main()
