// Session files (record/: SessionStore and what reads it): the input is the file. Opening
// validates it; then everything a user's command reads is read: the summary (inspect), every
// step of every episode (export, replay), the engine's configuration (resume) and the newest
// policy snapshot.

#include "cubedagger/record/session_config.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/record/session_tools.hpp"
#include "cubedagger/serialization.hpp"
#include "fuzz_util.hpp"

using namespace cubedagger;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::TempFile file(data, size, ".cdsession");
  if (!file.ok()) return 0;
  fuzz::expect_clean([&] {
    record::SessionStore store(file.path(), record::OpenMode::kReadOnly);
    (void)record::format_summary(record::summarize(store));
    for (const record::EpisodeInfo& e : store.episodes())
      fuzz::expect_clean([&] { store.for_each_step(e.episode, [](const record::StepRow&) {}); });
    fuzz::expect_clean([&] { (void)record::session_engine_config(store); });
    fuzz::expect_clean([&] {
      if (auto p = store.latest_policy()) (void)decode_policy(p->bytes, "snapshot");
    });
    (void)store.integrity_check(true);
  });
  return 0;
}
