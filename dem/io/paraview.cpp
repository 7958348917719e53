#include "dem/io/paraview.hpp"

#include <filesystem>
#include <unordered_map>

#include <fmt/format.h>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"

namespace shakedown::dem {

namespace {

constexpr int kVtkVertex = 1;
constexpr int kVtkLine = 3;

void append_header(std::string& out, std::size_t points, std::size_t cells) {
  out += "<?xml version=\"1.0\"?>\n";
  out +=
      "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n";
  out += "<UnstructuredGrid>\n";
  out += fmt::format("<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">\n", points, cells);
}

void append_footer(std::string& out) {
  out += "</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
}

/// A DataArray of doubles; `components` values per tuple (given whole in `values`).
void append_doubles(std::string& out, const char* name, int components,
                    const std::vector<double>& values) {
  out += fmt::format(
      "<DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\" "
      "format=\"ascii\">\n",
      name, components);
  for (std::size_t k = 0; k < values.size(); ++k)
    out += fmt::format("{:.17g}{}", values[k], (k + 1) % 6 == 0 ? '\n' : ' ');
  out += "\n</DataArray>\n";
}

template <class Int>
void append_integers(std::string& out, const char* type, const char* name,
                     const std::vector<Int>& values) {
  out += fmt::format("<DataArray type=\"{}\" Name=\"{}\" format=\"ascii\">\n", type, name);
  for (std::size_t k = 0; k < values.size(); ++k)
    out += fmt::format("{}{}", values[k], (k + 1) % 12 == 0 ? '\n' : ' ');
  out += "\n</DataArray>\n";
}

/// The disk centres as VTK points (z = 0).
void append_points(std::string& out, const Snapshot& s) {
  std::vector<double> xyz;
  xyz.reserve(3 * s.x.size());
  for (std::size_t k = 0; k < s.x.size(); ++k) xyz.insert(xyz.end(), {s.x[k], s.y[k], 0.0});
  out += "<Points>\n";
  append_doubles(out, "centre", 3, xyz);
  out += "</Points>\n";
}

/// The <Cells> block: every cell of one VTK type, given by its point indices and the end
/// offset of each cell in them.
void append_cells(std::string& out, const std::vector<std::int64_t>& connectivity,
                  const std::vector<std::int64_t>& offsets, int type) {
  out += "<Cells>\n";
  append_integers(out, "Int64", "connectivity", connectivity);
  append_integers(out, "Int64", "offsets", offsets);
  append_integers(out, "UInt8", "types", std::vector<int>(offsets.size(), type));
  out += "</Cells>\n";
}

/// Planar vectors (a_k, b_k, 0), interleaved as VTK's three components.
std::vector<double> planar_vectors(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out;
  out.reserve(3 * a.size());
  for (std::size_t k = 0; k < a.size(); ++k) out.insert(out.end(), {a[k], b[k], 0.0});
  return out;
}

std::string pvd(const std::vector<Snapshot>& snapshots, const char* series) {
  std::string out = "<?xml version=\"1.0\"?>\n";
  out += "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n";
  out += "<Collection>\n";
  for (const Snapshot& s : snapshots)
    out += fmt::format(
        "<DataSet timestep=\"{:.17g}\" group=\"\" part=\"0\" file=\"{}_{:06d}.vtu\"/>\n", s.time,
        series, s.cycle);
  out += "</Collection>\n</VTKFile>\n";
  return out;
}

}  // namespace

std::string paraview_folder(const std::string& run_path) {
  std::filesystem::path p(run_path);
  if (p.extension() == ".h5") p.replace_extension();
  return p.string() + "_paraview";
}

std::string disks_vtu(const Snapshot& s) {
  const std::size_t n = s.x.size();
  std::string out;
  append_header(out, n, n);
  out += "<PointData Scalars=\"radius\" Vectors=\"velocity\">\n";
  append_doubles(out, "radius", 1, s.radius);
  append_doubles(out, "velocity", 3, planar_vectors(s.vx, s.vy));
  append_doubles(out, "spin", 1, s.w);
  append_integers(out, "Int64", "id", s.id);
  out += "</PointData>\n";
  append_points(out, s);
  std::vector<std::int64_t> connectivity(n), offsets(n);
  for (std::size_t k = 0; k < n; ++k) {
    connectivity[k] = static_cast<std::int64_t>(k);
    offsets[k] = static_cast<std::int64_t>(k + 1);
  }
  append_cells(out, connectivity, offsets, kVtkVertex);
  append_footer(out);
  return out;
}

std::string contacts_vtu(const Snapshot& s) {
  const std::size_t n = s.x.size(), c = s.contact_i.size();
  require(s.contact_fn.size() == c && s.contact_ft.size() == c && s.contact_sliding.size() == c,
          "ParaView output: the snapshot of cycle " + std::to_string(s.cycle) +
              " has no normal and tangential forces (a run file from before shakedown 0.2.0)");
  std::unordered_map<std::int64_t, std::int64_t> row_of;  // disk id → point index
  for (std::size_t k = 0; k < n; ++k) row_of[s.id[k]] = static_cast<std::int64_t>(k);
  auto row = [&](std::int64_t id) {
    const auto it = row_of.find(id);
    require(it != row_of.end(), fmt::format("ParaView output: a contact of cycle {} names disk "
                                            "{}, which is not in the snapshot",
                                            s.cycle, id));
    return it->second;
  };
  std::string out;
  append_header(out, n, c);
  out += "<PointData Scalars=\"radius\">\n";
  append_doubles(out, "radius", 1, s.radius);
  out += "</PointData>\n";
  out += "<CellData Scalars=\"normal_force\" Vectors=\"force\">\n";
  append_doubles(out, "normal_force", 1, s.contact_fn);
  append_doubles(out, "tangential_force", 1, s.contact_ft);
  append_doubles(out, "force", 3, planar_vectors(s.contact_fx, s.contact_fy));
  append_integers(out, "UInt8", "sliding", s.contact_sliding);
  out += "</CellData>\n";
  append_points(out, s);
  std::vector<std::int64_t> connectivity, offsets;
  connectivity.reserve(2 * c);
  for (std::size_t k = 0; k < c; ++k) {
    connectivity.push_back(row(s.contact_i[k]));
    connectivity.push_back(row(s.contact_j[k]));
    offsets.push_back(static_cast<std::int64_t>(2 * (k + 1)));
  }
  append_cells(out, connectivity, offsets, kVtkLine);
  append_footer(out);
  return out;
}

void write_paraview(const std::string& folder, const std::vector<Snapshot>& snapshots) {
  io::StagedFolder out(folder, kParaviewKind);
  const std::filesystem::path staging = out.staging();
  for (const Snapshot& s : snapshots) {
    io::write_text_file((staging / fmt::format("disks_{:06d}.vtu", s.cycle)).string(),
                        disks_vtu(s));
    io::write_text_file((staging / fmt::format("contacts_{:06d}.vtu", s.cycle)).string(),
                        contacts_vtu(s));
  }
  io::write_text_file((staging / "disks.pvd").string(), pvd(snapshots, "disks"));
  io::write_text_file((staging / "contacts.pvd").string(), pvd(snapshots, "contacts"));
  out.commit();
}

}  // namespace shakedown::dem
