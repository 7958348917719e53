// The scene parser (dem/scene/scene.hpp): any bytes are a valid scene or an Error; an accepted
// scene's resolved text reads back to the same scene (to_toml's promise).
#include "dem/scene/scene.hpp"
#include "fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace shakedown;
  const std::string text = fuzz::text_of(data, size);
  dem::Scene scene;
  if (!fuzz::accepted([&] { scene = dem::parse_scene(text, "fuzz.toml"); })) return 0;
  const std::string resolved = dem::to_toml(scene);
  dem::Scene back;
  fuzz::check(fuzz::accepted([&] { back = dem::parse_scene(resolved, "fuzz.toml"); }),
              "the resolved scene of an accepted scene is refused");
  fuzz::check(dem::to_toml(back) == resolved, "the resolved scene does not read back the same");
  return 0;
}
