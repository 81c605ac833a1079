#include "cubedagger/scoop/protocol.hpp"

#include "cubedagger/random.hpp"

namespace cubedagger::scoop {
namespace {

constexpr std::uint64_t kTeachStream = 0x7363'7465'6163'6800ULL;   // "scteach"
constexpr std::uint64_t kTestStream = 0x7363'7465'7374'0000ULL;    // "sctest"
constexpr std::uint64_t kEngineStream = 0x7363'656e'6700ULL;       // "sceng"
constexpr std::uint64_t kHumanStream = 0x7363'6875'6d00ULL;        // "schum"
constexpr std::uint64_t kPersonStream = 0x7363'7065'7273'0000ULL;  // "scpers"

std::uint64_t of_trial(std::uint64_t seed, std::uint64_t stream, int trial) {
  return Rng::derive(Rng::derive(seed, stream), std::uint64_t(trial));
}

}  // namespace

std::uint64_t protocol_teaching_seed(std::uint64_t seed, int trial, int episode) {
  return Rng::derive(of_trial(seed, kTeachStream, trial), std::uint64_t(episode));
}

std::uint64_t protocol_test_seed(std::uint64_t seed, int trial, int test_index) {
  return Rng::derive(of_trial(seed, kTestStream, trial), std::uint64_t(test_index));
}

std::uint64_t protocol_engine_seed(std::uint64_t seed, int trial) {
  return of_trial(seed, kEngineStream, trial);
}

std::uint64_t protocol_human_seed(std::uint64_t seed, int trial) {
  return of_trial(seed, kHumanStream, trial);
}

std::uint64_t protocol_person_seed(std::uint64_t seed, int trial) {
  return of_trial(seed, kPersonStream, trial);
}

}  // namespace cubedagger::scoop
