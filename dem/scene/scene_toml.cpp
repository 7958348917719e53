// Writing a scene as TOML: every key of the key table, defaults filled in, with its unit as
// a comment; parse_scene reads the text back to an identical Scene.
#include <fmt/format.h>

#include <algorithm>
#include <string>
#include <string_view>
#include <type_traits>

#include "common/number_format.hpp"
#include "dem/detail/scene_keys.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

namespace {

using namespace detail;  // the key table: Key, Bounds, Dim, for_each_key

class Writer {
 public:
  explicit Writer(const Scene& scene) : scene_(scene) {
    std::string source = scene.source.empty() ? "(built in code)" : scene.source;
    std::replace_if(
        source.begin(), source.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
    text_ = fmt::format(
        "# shakedown scene, resolved: every key, defaults filled in\n# source: {}\n", source);
  }

  void operator()(Key key, const double& value, const Bounds& bounds) {
    line(key, toml_number(value), unit_label(bounds.dim));
  }
  void operator()(Key key, const int& value, const Bounds&) {
    line(key, std::to_string(value), "");
  }
  void operator()(Key key, const std::uint64_t& value, const Bounds&) {
    line(key, std::to_string(value), "");
  }
  void operator()(Key key, const bool& value, const Bounds&) {
    line(key, value ? "true" : "false", "");
  }
  void operator()(Key key, const std::string& value, const Bounds&) {
    line(key, toml_string(value), "");
  }
  template <class E>
  requires std::is_enum_v<E>
  void operator()(Key key, const E& value, const Bounds&) {
    // An invalid enum value is written as its number, so that reading it back fails loudly.
    const auto name = name_of(value);
    line(key, name ? toml_string(*name) : std::to_string(static_cast<long long>(value)), "");
  }

  [[nodiscard]] std::string text() const { return text_; }

 private:
  void line(Key key, const std::string& value, const std::string& unit) {
    if (key.table != table_) {
      text_ += fmt::format("\n[{}]\n", key.table);
      table_ = key.table;
    }
    text_ += fmt::format("{} = {}", key.name, value);
    if (!unit.empty()) text_ += fmt::format("  # [{}]", unit);
    text_ += '\n';
  }

  [[nodiscard]] std::string unit_label(Dim dim) const {
    const bool si = scene_.units == UnitSystem::si;
    switch (dim) {
      case Dim::length_scale:
        return scene_.length_unit();
      case Dim::density_scale:
        return si ? "kg/m^3" : "rho";
      case Dim::stress_scale:
      case Dim::stress:
        return scene_.stress_unit();
      case Dim::time:
        return scene_.time_unit();
      case Dim::rate:
        return "1/" + scene_.time_unit();
      case Dim::rate2:
        return "1/" + scene_.time_unit() + "^2";
      case Dim::mass:
        return si ? "kg/m" : "rho*lambda^2";
      default:
        return "";
    }
  }

  const Scene& scene_;
  std::string text_;
  std::string_view table_;
};

}  // namespace

std::string to_toml(const Scene& scene) {
  Writer writer(scene);
  for_each_key(scene, writer);
  return writer.text();
}

}  // namespace shakedown::dem
