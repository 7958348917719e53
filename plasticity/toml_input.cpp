#include "plasticity/toml_input.hpp"

#include <fmt/format.h>

#include "common/error.hpp"

namespace shakedown::plasticity {

toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& r = e.source();
    throw Error(fmt::format("{}:{}:{}: {}", source, r.begin.line, r.begin.column, e.description()));
  }
}

std::string toml_position(const toml::node& node, const std::string& source) {
  const auto& r = node.source();
  if (!r.begin) return source;
  return fmt::format("{}:{}:{}", source, r.begin.line, r.begin.column);
}

}  // namespace shakedown::plasticity
