#pragma once
// A linear policy on normalised observations, a = clip(W (s - mean) / std + b, -1, 1): the form
// of the experts trained by augmented random search (ARS V2-t, Mania et al. 2018), stored as a
// small text file under resources/experts/.

#include <string>

#include "cubedagger/environment.hpp"
#include "cubedagger/types.hpp"

namespace cubedagger::sim {

struct LinearPolicy {
  Vec mean;     ///< observation mean, |S|
  Vec stddev;   ///< observation standard deviation, |S| (floored at 1e-2 when trained)
  Mat weights;  ///< |A| x |S|
  Vec bias;     ///< |A|

  int observation_dim() const { return static_cast<int>(mean.size()); }
  int action_dim() const { return static_cast<int>(bias.size()); }
  /// a = clip(W (s - mean) / std + b, -1, 1).
  void act(const VecF& observation, Vec& action) const;

  /// Text format: a header line "cubedagger-linear-policy 1", then "obs_dim N", "action_dim M",
  /// then lines "mean ...", "std ...", M lines "w ...", one line "bias ...". Throws
  /// std::runtime_error naming the file, the line and the fix when it is missing or malformed.
  static LinearPolicy load(const std::string& path);
  void save(const std::string& path) const;
};

/// An Expert that runs a LinearPolicy; checks the observation size.
class LinearExpert final : public Expert {
 public:
  LinearExpert(std::string name, LinearPolicy policy)
      : name_(std::move(name)), policy_(std::move(policy)) {}
  std::string name() const override { return name_; }
  void act(const VecF& observation, Vec& action) override;
  const LinearPolicy& policy() const { return policy_; }

 private:
  std::string name_;
  LinearPolicy policy_;
};

}  // namespace cubedagger::sim
