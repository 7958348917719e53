// The model parser (plasticity/model.hpp): any bytes are a valid model or an Error; an
// accepted model's TOML reads back to the same model (to_toml's promise).
#include "fuzz/fuzz_input.hpp"
#include "plasticity/model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace shakedown;
  const std::string text = fuzz::text_of(data, size);
  plasticity::ModelParameters model;
  if (!fuzz::accepted([&] { model = plasticity::parse_model(text, "fuzz.toml"); })) return 0;
  const std::string written = plasticity::to_toml(model);
  plasticity::ModelParameters back;
  fuzz::check(fuzz::accepted([&] { back = plasticity::parse_model(written, "fuzz.toml"); }),
              "the TOML of an accepted model is refused");
  fuzz::check(plasticity::to_toml(back) == written, "the model does not read back the same");
  return 0;
}
