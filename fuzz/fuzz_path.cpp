// The loading-path parser (plasticity/path.hpp): any bytes are a valid path or an Error.
// Relative file names (a CSV table, a DEM run) resolve in examples/, where the seeds'
// files are.
#include "fuzz/fuzz_input.hpp"
#include "plasticity/path.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace shakedown;
  const std::string text = fuzz::text_of(data, size);
  (void)fuzz::accepted(
      [&] { (void)plasticity::parse_path(text, "fuzz.toml", SHAKEDOWN_EXAMPLES_DIR); });
  return 0;
}
