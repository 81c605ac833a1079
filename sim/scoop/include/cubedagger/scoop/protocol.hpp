#pragma once
// What scoop-study's trials and the studio's lockstep sessions that reproduce one share: the
// seeds (disjoint streams of one run seed for the teaching episodes' and the tests' initial
// states, the engine, the simulated human and the simulated person of each trial) and the
// camera's frame size.

#include <cstdint>

namespace cubedagger::scoop {

/// The rendered frame, pixels (scoop-study's --camera): the built-in encoder pools every frame to
/// 128 x 128, so 160 x 120 (the paper's 4:3 field of view) loses little and renders fast.
inline constexpr int kProtocolCameraWidth = 160;
inline constexpr int kProtocolCameraHeight = 120;

std::uint64_t protocol_teaching_seed(std::uint64_t seed, int trial, int episode);
std::uint64_t protocol_test_seed(std::uint64_t seed, int trial, int test_index);
std::uint64_t protocol_engine_seed(std::uint64_t seed, int trial);
std::uint64_t protocol_human_seed(std::uint64_t seed, int trial);
std::uint64_t protocol_person_seed(std::uint64_t seed, int trial);

}  // namespace cubedagger::scoop
