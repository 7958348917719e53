// The fit-file parser (calibration/fit.hpp): any bytes are a valid fit file or an Error.
// Run files named in it resolve in a folder of this process holding `a.h5` and `b.h5`
// (empty files: the parser only checks that the runs exist).
#include <fstream>

#include "calibration/fit.hpp"
#include "fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace shakedown;
  static const bool runs_made = [] {
    for (const char* name : {"a.h5", "b.h5"}) std::ofstream(fuzz::scratch() / name);
    return true;
  }();
  (void)runs_made;
  const std::string text = fuzz::text_of(data, size);
  (void)fuzz::accepted(
      [&] { (void)calibration::parse_fit_spec(text, "fuzz.toml", fuzz::scratch().string()); });
  return 0;
}
