// The `shakedown` program: a thin command-line layer over the libraries. Every error a
// user can cause arrives here as shakedown::Error and is printed on one line.
#include <csignal>
#include <cstdio>
#include <exception>
#include <filesystem>

#include <CLI/CLI.hpp>

#include "cli/commands.hpp"
#include "common/error.hpp"
#include "common/version.hpp"
#include "pipeline/demo_settings.hpp"

namespace {

/// `shakedown --version`: what this program is, how it was built, where its examples are.
std::string version_text() {
#ifdef SHAKEDOWN_WITH_MPI
  const char* mpi = "with MPI sweeps";
#else
  const char* mpi = "without MPI";
#endif
  const std::string examples = shakedown::pipeline::bundled_examples_folder();
  return std::string("shakedown ") + shakedown::kVersion + " (" + SHAKEDOWN_BUILD_TYPE +
         " build, " + mpi +
         ")\nexamples: " + (examples.empty() ? "not found beside the program" : examples);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"shakedown: DEM and nested-surface plasticity for the shakedown of granular layers"};
  app.set_version_flag("--version", version_text);
  app.require_subcommand(1);
  shakedown::cli::add_dem_commands(app);
  shakedown::cli::add_model_commands(app);
  shakedown::cli::add_calibration_commands(app);
  shakedown::cli::add_keys_command(app);
  shakedown::cli::install_interrupt_handler();
  // A file size limit (ulimit -f) makes the write fail with EFBIG, reported as an error
  // with the output removed, instead of killing the program with a half-written file.
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every other parse error (missing or directory input,
    // no subcommand, unknown option, a value out of an option's range) is bad input: 2.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const shakedown::NumericalFailure& e) {
    std::fprintf(stderr, "shakedown: %s\n", e.what());
    return 3;
  } catch (const shakedown::Error& e) {
    std::fprintf(stderr, "shakedown: error: %s\n", e.what());
    return shakedown::cli::g_interrupted ? 130 : 2;
  } catch (const std::filesystem::filesystem_error& e) {
    // A folder that cannot be created or a file that cannot be written: the user's input
    // (an output path), not a bug.
    std::fprintf(stderr, "shakedown: error: %s\n", e.what());
    return shakedown::cli::g_interrupted ? 130 : 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shakedown: internal error: %s\n", e.what());
    return 70;
  }
  return shakedown::cli::exit_status();
}
