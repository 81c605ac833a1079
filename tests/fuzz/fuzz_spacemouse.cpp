// The SpaceMouse configuration file (devices/input/src/spacemouse_config.cpp): parse, and a
// configuration that parses must write back and parse again to the same text.

#include <cstdlib>
#include <string>

#include "cubedagger/devices/spacemouse.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  cubedagger::fuzz::expect_clean([&] {
    using cubedagger::devices::SpaceMouseConfig;
    const SpaceMouseConfig c = SpaceMouseConfig::parse(text, "fuzz");
    const std::string again = c.to_text();
    if (SpaceMouseConfig::parse(again, "fuzz again").to_text() != again) std::abort();
    (void)cubedagger::devices::shape_spacemouse_axes(c, {512, -512, 0, 350, -350, 1});
  });
  return 0;
}
