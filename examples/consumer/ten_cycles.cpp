// Ten cycles of a scene's cyclic biaxial test through shakedown's library, printing the
// permanent deviatoric strain γ_N after each cycle. The example of examples/consumer
// (built against an installed shakedown by scripts/check_install.sh).
//
// Sample run:
//   ten_cycles SCENE.toml [key=value …]     e.g. ten_cycles quick_biaxial.toml grains.count=60
//
// 1. read the scene (with the overrides given, as `shakedown dem run --set` does) and set
//    it to ten cycles;
// 2. prepare the sample it asks for (or load its preparation.from_file);
// 3. run the cyclic test and print γ_N per cycle from the /cycles table.
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCENE.toml [section.key=value …]\n", argv[0]);
    return 2;
  }
  try {
    std::vector<std::string> overrides(argv + 2, argv + argc);
    overrides.push_back("loading.cycles=10");
    const shakedown::dem::Scene scene = shakedown::dem::read_scene(argv[1], overrides);
    const shakedown::dem::Packing packing = shakedown::dem::make_sample(scene);
    shakedown::dem::System system = shakedown::dem::system_from_packing(scene, packing);
    shakedown::dem::RunOptions options;
    options.preparation = packing.report;
    const shakedown::dem::RunResult result =
        shakedown::dem::run_cyclic_test(system, scene, options);
    const auto& cycle = result.cycles.values("cycle");
    const auto& gamma = result.cycles.values("gamma");
    std::printf("# %s, %d disks, Δσ = %g: permanent deviatoric strain per cycle\n",
                scene.source.c_str(), scene.grains.count, scene.loading.amplitude);
    std::printf("%5s %14s\n", "N", "gamma_N");
    for (std::size_t k = 0; k < cycle.size(); ++k)
      std::printf("%5.0f %14.6e\n", cycle[k], gamma[k]);
    std::printf("# %s after %d cycles\n", result.status.c_str(), result.cycles_done);
    return result.complete || result.collapsed ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ten_cycles: error: %s\n", e.what());
    return 2;
  }
}
