#pragma once
/// @file
/// A run's snapshots for ParaView (and any VTK reader), written when the scene sets
/// `output.paraview = true`: in the folder `<run file without .h5>_paraview/`
///
/// - `disks_<cycle>.vtu`: an unstructured grid, one point per disk at its centre (z = 0) with
///   one vertex cell each; point data `radius` [length], `velocity` (vx, vy, 0)
///   [length/time], `spin` (angular velocity about +z, counter-clockwise positive) [1/time]
///   and `id` (the disk's id, as in /snapshots);
/// - `contacts_<cycle>.vtu`: the contact network, the same points and one line cell per
///   touching pair (contact_i → contact_j); cell data `normal_force` f_n (along the unit
///   vector from contact_j to contact_i, repulsion positive), `tangential_force` f_t (along
///   that normal turned +90°), `force` (fx, fy, 0) = f_n n + f_t t on contact_i, all per unit
///   thickness [stress·length], and `sliding` (1: the tangential spring is at the Coulomb
///   cap μ f_n);
/// - `disks.pvd`, `contacts.pvd`: the two time series (timestep = the snapshot's time since
///   the start of cyclic loading [time], the `t` attribute in /snapshots).
///
/// VTK XML format 1.0 in ASCII, numbers with 17 significant digits, so a reader gets the
/// doubles of /snapshots exactly. In ParaView: open disks.pvd, filter Glyph (Sphere, scale
/// array `radius`, scale factor 2 — the glyph's size is a diameter); open contacts.pvd, colour
/// by `normal_force` (the force chains), threshold on `sliding`. The folder is written as a
/// whole: under `<folder>.partial`, swapped into place when complete (io::StagedFolder).

#include <string>
#include <vector>

#include "dem/protocols/biaxial.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

/// The kind of a ParaView folder (io::StagedFolder's marker): it replaces only a ParaView
/// folder of a run, or an empty folder.
inline constexpr const char* kParaviewKind = "paraview";

/// The folder write_run writes the snapshots of `run_path` to: `<run_path without .h5>_paraview`.
std::string paraview_folder(const std::string& run_path);

/// One snapshot's disks as VTU text (file comment).
std::string disks_vtu(const Snapshot& snapshot);
/// One snapshot's contact network as VTU text (file comment). Throws Error if a contact
/// names a disk id that is not in the snapshot.
std::string contacts_vtu(const Snapshot& snapshot);

/// Writes `snapshots` to `folder` (file comment), replacing an earlier folder of that name
/// only when complete. Throws Error if the folder cannot be written.
void write_paraview(const std::string& folder, const std::vector<Snapshot>& snapshots);

}  // namespace shakedown::dem
