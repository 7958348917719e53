// `shakedown keys`: the keys of every input file, printed from the tables their readers take
// their allowed keys from; docs/reference.md embeds the --markdown form
// (scripts/update_reference.sh, checked by the test docs_reference_matches_key_tables).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "calibration/fit.hpp"
#include "cli/commands.hpp"
#include "common/error.hpp"
#include "common/key_reference.hpp"
#include "dem/scene/scene.hpp"
#include "pipeline/demo_settings.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"

namespace shakedown::cli {

namespace {

std::vector<input::KeyDoc> keys_of(const std::string& kind) {
  if (kind == "scene") return dem::scene_keys();
  if (kind == "model") return plasticity::model_file_keys();
  if (kind == "path") return plasticity::path_file_keys();
  if (kind == "fit") return calibration::fit_file_keys();
  return pipeline::demo_settings_keys();
}

}  // namespace

void add_keys_command(CLI::App& app) {
  struct Options {
    std::string kind;
    bool markdown = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* keys = app.add_subcommand(
      "keys", "Print the keys of an input file: type, default, allowed range, meaning");
  keys->add_option("kind", o->kind, "scene, model, path, fit or settings (the main job's [demo])")
      ->required()
      ->check(CLI::IsMember({"scene", "model", "path", "fit", "settings"}));
  keys->add_flag("--markdown", o->markdown, "as a Markdown table (docs/reference.md)");
  keys->callback([o] {
    const std::string text = input::key_reference(keys_of(o->kind), o->markdown);
    std::fputs(text.c_str(), stdout);
  });
}

}  // namespace shakedown::cli
