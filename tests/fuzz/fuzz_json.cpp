// The project's JSON reading entry points: the parser (session metadata, robomimic env_args) and
// engine_config_from_json, which turns an episode's params_json into the engine's configuration
// (resume, replay, inspect).

#include <string>

#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_config.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  cubedagger::fuzz::expect_clean([&] {
    const cubedagger::record::Json j = cubedagger::record::json_parse(text, "fuzz");
    (void)cubedagger::record::json_dump(j);
    cubedagger::fuzz::expect_clean([&] {
      const cubedagger::EngineConfig c = cubedagger::record::engine_config_from_json(j);
      (void)cubedagger::record::json_dump(cubedagger::record::engine_config_json(c));
    });
  });
  return 0;
}
