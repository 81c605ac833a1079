// SimulatedHuman: the delay and the noise are what was configured, and a seed fixes the run.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

#include "cubedagger/teachers/simulated_human.hpp"

using namespace cubedagger;
using namespace cubedagger::devices;
using namespace cubedagger::teachers;

namespace {

// action_i = gain * observation_i (observation_i clipped to the action size).
class LinearExpert : public Expert {
 public:
  LinearExpert(int dim, double gain) : dim_(dim), gain_(gain) {}
  std::string name() const override { return "linear"; }
  void act(const VecF& observation, Vec& action) override {
    action.resize(dim_);
    for (int i = 0; i < dim_; ++i) action[i] = gain_ * observation[i];
  }

 private:
  int dim_;
  double gain_;
};

VecF filled(int n, float v) { return VecF::Constant(n, v); }

SimulatedHumanOptions manual(double delay_ms, double noise, std::uint64_t seed = 1) {
  SimulatedHumanOptions o;
  o.reaction_delay_ms = delay_ms;
  o.noise_std = noise;
  o.seed = seed;
  o.clock = SimulatedHumanOptions::Clock::kManual;
  o.control_period_s = 0.02;  // 50 Hz
  return o;
}

TEST(SimulatedHuman, AnswersAppearExactlyTheReactionDelayLater) {
  // 100 ms at 50 Hz is 5 steps: at step t the visible answer is the one to observation t - 5.
  SimulatedHuman human(std::make_shared<LinearExpert>(3, 0.01), 3, manual(100, 0.0));
  human.start();
  for (int t = 0; t < 40; ++t) {
    human.observe(filled(3, static_cast<float>(t)));
    const InputState s = human.latest();
    if (t < 5) {
      EXPECT_EQ(s.axes[0], 0.0) << "step " << t;
      EXPECT_EQ(human.last_observation_time_s(), -1.0);
    } else {
      EXPECT_NEAR(s.axes[0], 0.01 * (t - 5), 1e-12) << "step " << t;
      EXPECT_NEAR(human.last_observation_time_s(), 0.02 * (t - 5), 1e-9);
    }
    EXPECT_EQ(s.axes[3], 0.0);  // beyond the action size
  }
  // No delay: the answer to the current observation.
  SimulatedHuman quick(std::make_shared<LinearExpert>(2, 0.1), 2, manual(0, 0.0));
  quick.start();
  quick.observe(filled(2, 3.0f));
  EXPECT_NEAR(quick.latest().axes[1], 0.3, 1e-7);
}

// delay_in_periods() is the number of control periods after which the manual clock releases an
// answer, for delays that are and are not whole multiples of the period.
TEST(SimulatedHuman, DelayInPeriodsIsWhenTheAnswerAppears) {
  for (const double delay_ms : {0.0, 20.0, 20.5, 100.0, 200.0, 33.4}) {
    SimulatedHumanOptions o = manual(delay_ms, 0.0);
    SimulatedHuman human(std::make_shared<LinearExpert>(1, 1.0), 1, o);
    human.start();
    int first_visible = -1;
    for (int t = 0; t < 30 && first_visible < 0; ++t) {
      human.observe(filled(1, 1.0f));
      if (human.last_observation_time_s() >= 0) first_visible = t;
    }
    EXPECT_EQ(first_visible, o.delay_in_periods(o.control_period_s)) << delay_ms << " ms";
  }
}

TEST(SimulatedHuman, SteadyClockDelayIsWallClockTime) {
  SimulatedHumanOptions o;
  o.reaction_delay_ms = 80;
  o.noise_std = 0;
  SimulatedHuman human(std::make_shared<LinearExpert>(1, 0.5), 1, o);
  human.start();
  const auto t0 = std::chrono::steady_clock::now();
  human.observe(filled(1, 1.0f));
  EXPECT_EQ(human.latest().axes[0], 0.0);
  while (human.latest().axes[0] == 0.0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const double waited_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waited_ms, 80.0);
  EXPECT_LT(waited_ms, 400.0);  // generous: a loaded machine may be slow to wake us
  EXPECT_DOUBLE_EQ(human.latest().axes[0], 0.5);
}

TEST(SimulatedHuman, NoiseHasTheConfiguredStandardDeviation) {
  constexpr double kStd = 0.1;
  constexpr int kSteps = 20000;
  SimulatedHuman human(std::make_shared<LinearExpert>(2, 0.0), 2, manual(0, kStd, 42));
  human.start();
  double sum = 0, sum_sq = 0;
  for (int t = 0; t < kSteps; ++t) {
    human.observe(filled(2, 0.0f));
    const double a = human.latest().axes[1];
    sum += a;
    sum_sq += a * a;
  }
  const double mean = sum / kSteps;
  const double sd = std::sqrt(sum_sq / kSteps - mean * mean);
  EXPECT_NEAR(mean, 0.0, 4 * kStd / std::sqrt(kSteps));
  // The sample standard deviation of 20000 draws is within 2 % of the true one (> 5 sigma).
  EXPECT_NEAR(sd, kStd, 0.02 * kStd);
}

TEST(SimulatedHuman, NoisyActionsStayInRange) {
  SimulatedHuman human(std::make_shared<LinearExpert>(1, 1.0), 1, manual(0, 0.5, 3));
  human.start();
  for (int t = 0; t < 1000; ++t) {
    human.observe(filled(1, 0.95f));
    const double a = human.latest().axes[0];
    EXPECT_LE(a, 1.0);
    EXPECT_GE(a, -1.0);
  }
}

TEST(SimulatedHuman, TheSeedFixesTheRun) {
  auto run = [](std::uint64_t seed) {
    SimulatedHuman h(std::make_shared<LinearExpert>(3, 0.1), 3, manual(60, 0.2, seed));
    h.start();
    std::vector<double> out;
    for (int t = 0; t < 50; ++t) {
      h.observe(filled(3, static_cast<float>(t % 7)));
      for (double a : h.latest().axes) out.push_back(a);
    }
    return out;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

TEST(SimulatedHuman, WideActionsKeepEveryDimensionInLastAction) {
  SimulatedHuman human(std::make_shared<LinearExpert>(8, 0.1), 8, manual(0, 0.0));
  human.start();
  VecF obs(8);
  for (int i = 0; i < 8; ++i) obs[i] = static_cast<float>(i);
  human.observe(obs);
  const Vec a = human.last_action();
  ASSERT_EQ(a.size(), 8);
  EXPECT_NEAR(a[7], 0.7, 1e-6);
  EXPECT_NEAR(human.latest().axes[5], 0.5, 1e-6);
}

TEST(SimulatedHuman, StatusAndBadArguments) {
  SimulatedHuman human(std::make_shared<LinearExpert>(1, 1.0), 1, manual(0, 0));
  EXPECT_EQ(human.status().health, Health::kConnecting);
  EXPECT_FALSE(human.latest().connected);
  human.start();
  EXPECT_TRUE(human.status().ok());
  EXPECT_TRUE(human.latest().connected);
  EXPECT_NE(human.name().find("linear"), std::string::npos);
  human.stop();
  EXPECT_FALSE(human.latest().connected);

  auto message = [](auto&& make) {
    try {
      make();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([] { SimulatedHuman h(nullptr, 1, {}); }).find("needs an expert"),
            std::string::npos);
  EXPECT_NE(message([] {
              SimulatedHuman h(std::make_shared<LinearExpert>(1, 1.0), 0, {});
            }).find("at least 1"),
            std::string::npos);
  SimulatedHumanOptions bad;
  bad.reaction_delay_ms = -5;
  EXPECT_NE(message([&] {
              SimulatedHuman h(std::make_shared<LinearExpert>(1, 1.0), 1, bad);
            }).find("reaction_delay_ms"),
            std::string::npos);
  bad = {};
  bad.noise_std = -1;
  EXPECT_NE(message([&] {
              SimulatedHuman h(std::make_shared<LinearExpert>(1, 1.0), 1, bad);
            }).find("noise_std"),
            std::string::npos);
}

TEST(SimulatedHuman, ResetForgetsPendingAnswers) {
  SimulatedHuman human(std::make_shared<LinearExpert>(1, 0.1), 1, manual(40, 0));
  human.start();
  human.observe(filled(1, 5.0f));
  human.observe(filled(1, 5.0f));
  human.reset();
  human.observe(filled(1, 1.0f));  // 2 steps of delay: not yet visible
  EXPECT_EQ(human.latest().axes[0], 0.0);
  human.observe(filled(1, 2.0f));
  human.observe(filled(1, 3.0f));
  EXPECT_NEAR(human.latest().axes[0], 0.1, 1e-7);
}

}  // namespace
