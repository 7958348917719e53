// The key reference of a scene file (`shakedown keys scene`, docs/reference.md): one row per
// key of the key table, with its type, default, allowed range and dimension.
#include <fmt/format.h>

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include "common/key_reference.hpp"
#include "common/number_format.hpp"
#include "dem/detail/scene_keys.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

namespace {

using namespace detail;  // the key table: Key, Bounds, Dim, for_each_key

/// One KeyDoc per key of a default scene: type, default, allowed range and dimension from the
/// visitor's own fields and bounds.
class Documenter {
 public:
  void operator()(Key key, const double& value, const Bounds& bounds) {
    std::string meaning(key.meaning);
    if (const std::string_view dim = dimension(bounds.dim); !dim.empty())
      meaning += fmt::format(" [{}]", dim);
    add(key, "number", toml_number(value), input::range_text(bounds), meaning);
  }
  void operator()(Key key, const int& value, const Bounds& bounds) {
    add(key, "integer", std::to_string(value), input::range_text(bounds), std::string(key.meaning));
  }
  void operator()(Key key, const std::uint64_t& value, const Bounds&) {
    // TOML integers are signed 64-bit (Validator).
    add(key, "integer", std::to_string(value),
        fmt::format("0 … {}", std::numeric_limits<std::int64_t>::max()), std::string(key.meaning));
  }
  void operator()(Key key, const bool& value, const Bounds&) {
    add(key, "boolean", value ? "true" : "false", "true, false", std::string(key.meaning));
  }
  void operator()(Key key, const std::string& value, const Bounds&) {
    add(key, "string", toml_string(value), "", std::string(key.meaning));
  }
  template <class E>
  requires std::is_enum_v<E>
  void operator()(Key key, const E& value, const Bounds&) {
    add(key, "string", toml_string(name_of(value).value_or("?")), allowed_names(E{}),
        std::string(key.meaning));
  }

  std::vector<input::KeyDoc> keys;

 private:
  void add(Key key, std::string type, std::string fallback, std::string allowed,
           std::string meaning) {
    keys.push_back({std::string(key.table), std::string(key.name), std::move(type),
                    std::move(fallback), std::move(allowed), std::move(meaning)});
  }
  // The dimension in words: the unit is the scene's (reduced or SI).
  static std::string_view dimension(Dim dim) {
    switch (dim) {
      case Dim::length_scale:
        return "length";
      case Dim::density_scale:
        return "mass per volume";
      case Dim::stress_scale:
      case Dim::stress:
        return "stress";
      case Dim::time:
        return "time";
      case Dim::rate:
        return "1/time";
      case Dim::rate2:
        return "1/time²";
      case Dim::mass:
        return "mass per unit thickness";
      default:
        return "";
    }
  }
};

}  // namespace

std::vector<input::KeyDoc> scene_keys() {
  const Scene defaults;
  Documenter documenter;
  for_each_key(defaults, documenter);
  // The time step's bound depends on the integrator: the other one's bound is added.
  Scene gear5_scene;
  gear5_scene.integration.integrator = IntegratorKind::gear5;
  Documenter other;
  for_each_key(std::as_const(gear5_scene), other);
  for (std::size_t i = 0; i < documenter.keys.size(); ++i)
    if (other.keys[i].allowed != documenter.keys[i].allowed)
      documenter.keys[i].allowed += "; with gear5: " + other.keys[i].allowed;
  return documenter.keys;
}

}  // namespace shakedown::dem
