#pragma once
/// @file
/// The two TOML reading steps the model, path and fit files share: parsing text with the
/// syntax error turned into an Error that names file:line:column, and the file:line:column
/// of a node for messages about its value.

#include <string>

#include <toml++/toml.h>

namespace shakedown::plasticity {

/// Parses `text`; a syntax error throws Error "source:line:column: description".
toml::table parse_toml(const std::string& text, const std::string& source);

/// "source:line:column" of `node`, or `source` when the node has no position.
std::string toml_position(const toml::node& node, const std::string& source);

}  // namespace shakedown::plasticity
