// libFuzzer's entry point for one target; TANK_FUZZ_ENTRY names the function.
#include "fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return tank::fuzz::TANK_FUZZ_ENTRY(data, size);
}
