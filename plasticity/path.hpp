#pragma once
/// @file
/// Loading paths for a single material point in the (p, q) / (ε_v, γ) pairs. Each of
/// the two components is stress- or strain-controlled (mixed paths are one of each), and
/// its prescribed value is a function of time: constant + cosine cycles (the DEM biaxial
/// path, docs/physics.md §2.4) or a piecewise-linear table.
///
/// The DEM path: σ_1 = P0, σ_2 = P0 [1 + (Δσ/2)(1 − cos 2πt/t0)], i.e.
///   q(t) = (P0 Δσ / 4)(1 − cos 2πt/t0),   p(t) = P0 + q(t),
/// both stress-controlled; q_max − q_min = P0 Δσ / 2.
///
/// Cycle N spans [(N−1) T, N T] with T = period; "rising half" = its first half, as in dem/.

#include <string>
#include <vector>

#include "common/key_reference.hpp"

namespace shakedown::plasticity {

enum class Control { stress, strain };

/// The prescribed history of one component (p or ε_v; q or γ).
struct Channel {
  enum class Kind {
    cosine,  ///< v(t) = base + range (1 − cos 2πt/period) / 2
    table,   ///< piecewise linear through (times[i], values[i]); constant after the end
  };
  Control control = Control::stress;
  Kind kind = Kind::cosine;
  double base = 0.0;
  double range = 0.0;
  double period = 1.0;
  std::vector<double> times, values;

  [[nodiscard]] double value(double t) const;
  /// dv/dt; for a table the slope of the segment [t_i, t_{i+1}) that contains t
  /// (right derivative at a knot).
  [[nodiscard]] double rate(double t) const;
};

/// A complete path: both components, the cycle structure and labels.
struct LoadPath {
  Channel p;            ///< p (stress) or ε_v (strain)
  Channel q;            ///< q (stress) or γ (strain)
  double period = 1.0;  ///< cycle length T [time]
  int cycles = 1;       ///< the path ends at cycles · period
  std::string description;
  std::string stress_unit = "k_n", time_unit = "t_s";
  /// For the DEM path: the values it was built from (0 otherwise).
  double p0 = 0.0, amplitude = 0.0;
  /// The file the path's values were read from (a table's CSV, a DEM run), "" if none.
  std::string source_file;

  [[nodiscard]] double end_time() const { return period * cycles; }
  /// Times in (0, end) where a component's rate is discontinuous or changes sign (table
  /// knots; for cosine channels the half periods): integrators stop there. Sorted, unique.
  [[nodiscard]] std::vector<double> breakpoints() const;
};

/// The DEM biaxial path of docs/physics.md §2.4. Throws Error unless p0 > 0, amplitude ≥ 0
/// finite, period > 0 and cycles ≥ 1.
LoadPath cyclic_biaxial_path(double p0, double amplitude, double period, int cycles);

/// The path a DEM run applied, rebuilt exactly from its /meta (p0, amplitude, period of the
/// CyclicLoad the DEM applied, and the cycles the file holds); its /history's t, sigma1 and
/// sigma2 must be finite. Errors name the file and dataset.
/// With `require_cycles` false a run without a complete cycle (collapse in cycle 1) gives
/// the path's shape with cycles = 1.
LoadPath path_from_dem_file(const std::string& h5_path, bool require_cycles = true);

/// Throws Error (naming `source`) if a table channel of `path` ends before the path does
/// (cycles × period): a table is never extended by holding its last row. Called by the
/// parsers, and again by whoever changes `path.cycles` afterwards.
void check_path_length(const LoadPath& path, const std::string& source);

/// Every key of a path file (`shakedown keys path`); parse_path() allows these keys only.
std::vector<input::KeyDoc> path_file_keys();

/// A path from a TOML file with a [path] table:
///   kind = "cyclic"   p0, amplitude, period, cycles           (the DEM path)
///   kind = "table"    file = "x.csv" (columns t and two of p, q, eps_v, gamma),
///                     p_control / q_control = "stress" | "strain", period, cycles
///   kind = "dem"      file = "run.h5"                          (path_from_dem_file)
/// Relative file names are resolved beside the TOML file. `overrides` are "path.key=value"
/// strings (`--set`, input::apply_overrides) applied to the text before it is read; a DEM
/// run has no keys to override (an Error).
LoadPath load_path(const std::string& toml_path, const std::vector<std::string>& overrides = {});

/// Parses a path from TOML text; `source` names it in errors and `directory` resolves
/// relative file names.
LoadPath parse_path(const std::string& toml_text, const std::string& source,
                    const std::string& directory, const std::vector<std::string>& overrides = {});

}  // namespace shakedown::plasticity
