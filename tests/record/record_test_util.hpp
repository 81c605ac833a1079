#pragma once
// Shared helpers of the recording tests: temporary folders, recorder configurations and steps of
// known content.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "cubedagger/record/recorder.hpp"
#include "cubedagger/types.hpp"

namespace cubedagger::record::test {

/// A fresh folder under /tmp, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string templ = (std::filesystem::temp_directory_path() / "cdrec-XXXXXX").string();
    char* p = ::mkdtemp(templ.data());
    if (!p) throw std::runtime_error("mkdtemp failed");
    path_ = p;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

/// A recorder's configuration for steps of `heads` heads, `action_dim` action and `state_dim`
/// state entries; the rest as RecorderConfig has it.
inline RecorderConfig recorder_config(int heads, int action_dim, int state_dim) {
  RecorderConfig c;
  c.state_dim = state_dim;
  c.action_dim = action_dim;
  c.heads = heads;
  return c;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// A value in [-1, 1) that depends only on its arguments (splitmix64 of their mix).
inline double known_value(std::int64_t episode, std::int64_t step, std::int64_t field,
                          std::int64_t index) {
  std::uint64_t z = std::uint64_t(episode) * 0x9E3779B97F4A7C15ull ^
                    std::uint64_t(step) * 0xBF58476D1CE4E5B9ull ^
                    std::uint64_t(field) * 0x94D049BB133111EBull ^ std::uint64_t(index + 1);
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return double(z >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

/// Fill every field of `r` (sized K, A, S) with content determined by (episode, step).
inline void fill_known_step(StepRecord& r, std::int64_t episode, std::int64_t step) {
  r.episode = episode;
  r.step = step;
  r.time_s = double(step) / 30.0;
  for (Eigen::Index i = 0; i < r.state.size(); ++i)
    r.state[i] = float(known_value(episode, step, 0, i));
  r.has_expert = (step % 5) != 4;
  for (Eigen::Index i = 0; i < r.expert_action.size(); ++i)
    r.expert_action[i] = r.has_expert ? known_value(episode, step, 1, i) : 0.0;
  auto fill_mat = [&](Mat& m, int field) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = known_value(episode, step, field, i);
  };
  fill_mat(r.means, 2);
  fill_mat(r.scales, 3);
  fill_mat(r.noise, 4);
  fill_mat(r.candidates, 5);
  auto fill_vec = [&](Vec& v, int field) {
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = known_value(episode, step, field, i);
  };
  fill_vec(r.weights, 6);
  fill_vec(r.rho, 7);
  fill_vec(r.p, 8);
  fill_vec(r.agent_action, 9);
  fill_vec(r.executed, 10);
  r.source = static_cast<ActionSource>(step % 4);
  r.mixing_beta = known_value(episode, step, 11, 0);
  r.gate = (step % 3) == 0;
  r.policy_version = episode;
  r.camera_frame = step * 2 + 1;
  r.policy_fault = (step % 7) == 6;
  r.timings.policy_us = 1.5;
  r.timings.noise_us = 2.5;
  r.timings.decision_us = 3.5;
  r.timings.total_us = 7.5;
}

inline double known_reward(std::int64_t episode, std::int64_t step) {
  return known_value(episode, step, 12, 0);
}

/// True when every stored field equals the known content of (episode, step).
inline ::testing::AssertionResult matches_known(const StepRecord& got, double reward,
                                                std::int64_t episode, std::int64_t step) {
  StepRecord want;
  want.resize(int(got.means.rows()), int(got.executed.size()), int(got.state.size()));
  fill_known_step(want, episode, step);
  auto fail = [&](const char* what) {
    return ::testing::AssertionFailure()
           << "episode " << episode << " step " << step << ": field '" << what << "' differs";
  };
  if (got.episode != episode || got.step != step) return fail("index");
  if (got.time_s != want.time_s) return fail("time_s");
  if (got.state != want.state) return fail("state");
  if (got.has_expert != want.has_expert) return fail("has_expert");
  if (got.expert_action != want.expert_action) return fail("expert_action");
  if (got.means != want.means) return fail("means");
  if (got.scales != want.scales) return fail("scales");
  if (got.noise != want.noise) return fail("noise");
  if (got.candidates != want.candidates) return fail("candidates");
  if (got.weights != want.weights) return fail("weights");
  if (got.rho != want.rho) return fail("rho");
  if (got.p != want.p) return fail("p");
  if (got.agent_action != want.agent_action) return fail("agent_action");
  if (got.executed != want.executed) return fail("executed");
  if (got.source != want.source) return fail("source");
  if (got.mixing_beta != want.mixing_beta) return fail("mixing_beta");
  if (got.gate != want.gate) return fail("gate");
  if (got.policy_version != want.policy_version) return fail("policy_version");
  if (got.camera_frame != want.camera_frame) return fail("camera_frame");
  if (got.policy_fault != want.policy_fault) return fail("policy_fault");
  if (got.timings.total_us != want.timings.total_us) return fail("timings");
  if (reward != known_reward(episode, step)) return fail("reward");
  return ::testing::AssertionSuccess();
}

}  // namespace cubedagger::record::test
