// Validating a scene: every key within its range (the key table's bounds), the scales fixed
// in reduced units, and the limits that several keys set together.
#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>

#include "common/error.hpp"
#include "common/number_format.hpp"
#include "dem/detail/scene_keys.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

namespace {

using namespace detail;  // the key table: Key, Bounds, Dim, for_each_key

class Validator {
 public:
  explicit Validator(const Scene& scene)
      : scene_(scene), source_(scene.source.empty() ? "scene" : scene.source) {}

  void operator()(Key key, const double& value, const Bounds& bounds) const {
    if (is_scale(bounds.dim) && scene_.units == UnitSystem::reduced && value != 1.0) {
      throw Error(fmt::format(
          "{}: {} = {} is not allowed: units = \"reduced\" fixes {} = 1 (the unit of {}); use "
          "units = \"SI\" to give the scales grains.mean_radius [m], grains.density [kg/m³] and "
          "contact.k_n [Pa]",
          source_, full_name(key), number_text(value), full_name(key),
          bounds.dim == Dim::length_scale    ? "length"
          : bounds.dim == Dim::density_scale ? "density"
                                             : "stress"));
    }
    if (!std::isfinite(value)) {
      throw Error(fmt::format("{}: {} = {} is not a finite number: allowed {}", source_,
                              full_name(key), number_text(value), input::range_text(bounds)));
    }
    if (!bounds.contains(value)) throw_out_of_range(source_, key, number_text(value), bounds);
  }

  void operator()(Key key, const int& value, const Bounds& bounds) const {
    if (!bounds.contains(value)) throw_out_of_range(source_, key, std::to_string(value), bounds);
  }

  void operator()(Key key, const std::uint64_t& value, const Bounds&) const {
    // TOML integers are signed 64-bit: a larger seed could not be written to a scene file.
    constexpr auto max = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
    if (value > max) {
      throw Error(
          fmt::format("{}: {} = {} is out of range: allowed 0 … {} (TOML integers are "
                      "signed 64-bit)",
                      source_, full_name(key), value, max));
    }
  }

  void operator()(Key, const bool&, const Bounds&) const {}
  void operator()(Key, const std::string&, const Bounds&) const {}

  template <class E>
  requires std::is_enum_v<E>
  void operator()(Key key, const E& value, const Bounds&) const {
    if (!name_of(value)) {
      throw Error(fmt::format("{}: {} has an invalid value ({}): allowed values are {}", source_,
                              full_name(key), static_cast<long long>(value), allowed_names(E{})));
    }
  }

 private:
  const Scene& scene_;
  std::string source_;
};

}  // namespace

void validate(const Scene& scene) {
  for_each_key(scene, Validator(scene));
  if (scene.output.paraview && scene.output.snapshot_every_cycles == 0)
    throw Error(fmt::format(
        "{}: output.paraview = true writes the snapshots for ParaView, but "
        "output.snapshot_every_cycles = 0 takes none: set output.snapshot_every_cycles to 1 … "
        "10000000 (cycles between snapshots), or output.paraview = false",
        scene.source.empty() ? "scene" : scene.source));
  // Sizes derived from several keys, each within its own range: the tables a run holds in
  // memory until it writes them.
  const std::string source = scene.source.empty() ? "scene" : scene.source;
  const double rows = static_cast<double>(scene.output.samples_per_cycle) * scene.loading.cycles;
  if (rows > kMaxTableRows)
    throw Error(fmt::format(
        "{}: output.samples_per_cycle = {} × loading.cycles = {} is {:.3g} /history rows, more "
        "than the {:.0e} a run holds in memory: lower output.samples_per_cycle (≥ 4) or "
        "loading.cycles (at most {} with this sampling)",
        source, scene.output.samples_per_cycle, scene.loading.cycles, rows, kMaxTableRows,
        static_cast<long long>(kMaxTableRows / scene.output.samples_per_cycle)));
  if (scene.output.snapshot_every_cycles > 0) {
    const double disks = (std::floor(static_cast<double>(scene.loading.cycles) /
                                     scene.output.snapshot_every_cycles) +
                          1.0) *
                         static_cast<double>(scene.grains.count);
    if (disks > kMaxTableRows)
      throw Error(fmt::format(
          "{}: snapshots every output.snapshot_every_cycles = {} of loading.cycles = {} cycles "
          "of grains.count = {} disks are {:.3g} disk states, more than the {:.0e} a run holds "
          "in memory: raise output.snapshot_every_cycles or set it to 0 (no snapshots)",
          source, scene.output.snapshot_every_cycles, scene.loading.cycles, scene.grains.count,
          disks, kMaxTableRows));
  }
}

}  // namespace shakedown::dem
