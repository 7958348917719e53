// Output folders and the names a sweep writes, checked before any work.
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/sweep_command.hpp"
#include "common/error.hpp"
#include "dem/sweep.hpp"

namespace shakedown::cli {

namespace fs = std::filesystem;

void prepare_output_folder(const std::string& folder) {
  std::error_code ec;
  const fs::path parent = fs::path(io::without_trailing_slash(folder)).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec)
    throw Error(fmt::format("cannot create the folder {} (for {}): {}", parent.string(), folder,
                            ec.message()));
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec))
    throw Error(fmt::format("-o {} is an existing file, not a folder; give another -o", folder));
}

std::unique_ptr<io::OutputPlan> claim_sweep_outputs(const SweepSetup& setup, bool merge,
                                                    bool lock_folder) {
  prepare_output_folder(setup.folder);
  auto plan = std::make_unique<io::OutputPlan>();
  plan->input(setup.scene.source);
  plan->input(setup.scene.preparation.from_file);
  if (lock_folder)
    plan->folder(setup.folder);
  else
    plan->file(setup.folder, /*lock=*/false);  // named: checked, locked by the shard
  if (merge)
    for (std::size_t k = 0; k < setup.run_count(); ++k) plan->input(setup.run_path(k));
  else
    dem::declare_sweep_outputs(*plan, setup.scene, setup.seeds, setup.ensemble, setup.amplitudes,
                               setup.folder, setup.csv);
  for (const char* table : {"sweep_summary.csv", "sweep_limits.csv", "sweep_ensemble.csv"})
    plan->file((fs::path(setup.folder) / table).string(), false);
  plan->claim();
  return plan;
}

}  // namespace shakedown::cli
