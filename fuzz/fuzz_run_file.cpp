// The DEM run-file reader (calibration/dem_run.hpp, over common/dem_run_file and the HDF5
// reader): the bytes are written to a file of this process and read as a run; any bytes
// are a valid run or an Error.
#include <fstream>

#include "calibration/dem_run.hpp"
#include "fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace shakedown;
  const std::string path = (fuzz::scratch() / "run.h5").string();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  (void)fuzz::accepted([&] { (void)calibration::load_dem_run(path); });
  return 0;
}
