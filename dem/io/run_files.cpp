#include "dem/io/run_files.hpp"

#include <filesystem>
#include <system_error>

#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/paraview.hpp"

namespace shakedown::dem {

void declare_run_outputs(io::OutputPlan& plan, const std::string& output, const Scene& scene,
                         bool csv, bool lock) {
  for (const std::string& file : {output, io::incomplete_path(output)}) {
    plan.file(file, lock);
    if (csv)
      for (const std::string& table : run_csv_paths(file)) plan.file(table, lock);
    if (scene.output.paraview) plan.report_folder(paraview_folder(file), kParaviewKind);
  }
  plan.file(checkpoint_path(output), lock);
}

std::string publish_run(const std::string& output, const Scene& scene, const RunResult& result,
                        bool csv) {
  std::string path = io::result_path(output, finished(result));
  io::PendingFiles pending;
  write_run(path, scene, result, &pending);
  if (csv) write_run_csv(path, result, &pending);
  pending.publish();
  if (!interrupted(result)) {
    std::error_code ignored;
    std::filesystem::remove(checkpoint_path(output), ignored);
  }
  return path;
}

}  // namespace shakedown::dem
