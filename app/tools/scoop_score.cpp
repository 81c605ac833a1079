// cubedagger-scoop-score: the scripted expert's and a random policy's scores on the scooping
// robot, one line per seed, then the means and the physics cost per control step.
//   cubedagger-scoop-score [--seeds N] [--steps N] [--expert phased|reactive|field] [--rate]
//                          [--balls around|in-view]
//                          [--trace SEED]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "cubedagger/options/options.hpp"
#include "cubedagger/random.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"

using namespace cubedagger;

namespace {

// The expert an --expert name makes, and its reactive part (for the trace) when it has one.
struct ScoopExpertUnderTest {
  std::unique_ptr<Expert> expert;
  const scoop::ReactiveScoopExpert* reactive = nullptr;
};

ScoopExpertUnderTest expert_from_options(const options::ArgParser& p, scoop::ScoopRobot& robot) {
  const std::string kind = p.get("expert");
  scoop::ScoopExpertKind k{};
  try {
    k = scoop::scoop_expert_from_string(kind);
  } catch (const std::invalid_argument& e) {
    throw options::UsageError(std::string("--expert: ") + e.what());
  }
  ScoopExpertUnderTest out;
  out.expert = scoop::make_scoop_expert(k, robot, p.flag_set("rate"));
  Expert* goal_expert = out.expert.get();
  if (auto* rate = dynamic_cast<scoop::RateLimitedScoopExpert*>(goal_expert))
    goal_expert = &rate->inner();
  out.reactive = dynamic_cast<scoop::ReactiveScoopExpert*>(goal_expert);
  return out;
}

// One --trace line: the pose, the reactive expert's ball and decision, and each ball in the net's
// frame (* in the net, then whether it counted).
void print_trace_row(int t, const scoop::ScoopRobot& robot,
                     const scoop::ReactiveScoopExpert* reactive) {
  const Vec q = robot.torso_pose();
  const auto pv = robot.privileged();
  std::printf("  t %4d  pose %6.3f %6.3f %5.3f  pitch %6.3f yaw %6.3f  ball %d  %d ", t, q[0], q[1],
              q[2], q[4], q[5], reactive != nullptr ? reactive->current_ball() : -1,
              reactive != nullptr ? int(reactive->decision()) : -1);
  for (int b = 0; b < scoop::kBalls; ++b) {
    const auto& n = pv.ball_in_net_frame[std::size_t(b)];
    std::printf(" | %c%d %5.2f %5.2f %5.2f", pv.in_net[std::size_t(b)] ? '*' : ' ',
                int(pv.scooped[std::size_t(b)]), n.x(), n.y(), n.z());
  }
  std::printf("\n");
}

// The expert's episode on a seed: its score, the step at which each ball counted, and the wall
// time of its steps.
struct ExpertEpisode {
  int score = 0;
  int when[3] = {-1, -1, -1};
  double wall_s = 0;
};

ExpertEpisode run_expert(scoop::ScoopRobot& robot, const ScoopExpertUnderTest& under_test, int seed,
                         int steps, bool trace) {
  Expert& expert = *under_test.expert;
  VecF obs;
  Vec a(6);
  ExpertEpisode out;
  robot.reset(std::uint64_t(seed), obs);
  expert.reset();
  const auto t0 = std::chrono::steady_clock::now();
  for (int t = 0; t < steps; ++t) {
    expert.act(obs, a);
    if (trace && t % 10 == 0) print_trace_row(t, robot, under_test.reactive);
    robot.step(a, obs);
    const auto pv = robot.privileged();
    for (int b = 0; b < scoop::kBalls; ++b) {
      if (pv.scooped[std::size_t(b)] && out.when[b] < 0) out.when[b] = t;
    }
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.score = robot.score();
  return out;
}

// A uniformly random policy's score on the same seed.
int run_random(scoop::ScoopRobot& robot, int seed, int steps) {
  VecF obs;
  Vec a(6);
  Rng rng(Rng::derive(std::uint64_t(seed), 77));
  robot.reset(std::uint64_t(seed), obs);
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < 6; ++i) a[i] = rng.uniform(-1.0, 1.0);
    robot.step(a, obs);
  }
  return robot.score();
}

// One line per seed, then the means and the expert episodes' wall time per control step.
void score_seeds(const options::ArgParser& p, int seeds, int steps) {
  scoop::ScoopConfig cfg;
  cfg.episode_steps = steps;
  try {
    cfg.balls = scoop::ball_layout_from_string(p.get("balls"));
  } catch (const std::invalid_argument& e) {
    throw options::UsageError(std::string("--balls: ") + e.what());
  }
  scoop::ScoopRobot robot(cfg);
  const ScoopExpertUnderTest expert = expert_from_options(p, robot);
  const long long trace = p.has("trace") ? p.get_int("trace", 0, 1000000) : -1;
  double expert_sum = 0, random_sum = 0, physics_s = 0;
  long long physics_steps = 0;
  int at_least_two = 0;
  std::printf("seed  expert  (steps at which front/right/left counted)  random\n");
  for (int seed = 0; seed < seeds; ++seed) {
    const ExpertEpisode ex = run_expert(robot, expert, seed, steps, seed == trace);
    physics_s += ex.wall_s;
    physics_steps += steps;
    const int e = ex.score;
    const int r = run_random(robot, seed, steps);
    expert_sum += e;
    random_sum += r;
    at_least_two += e >= 2 ? 1 : 0;
    std::printf("%4d  %6d  (%d %d %d)  %6d\n", seed, e, ex.when[0], ex.when[1], ex.when[2], r);
  }
  std::printf("mean score: expert %.2f, random %.2f; expert >= 2 on %d of %d seeds\n",
              expert_sum / seeds, random_sum / seeds, at_least_two, seeds);
  std::printf("expert episode cost: %.0f us per control step (wall, incl. expert)\n",
              1e6 * physics_s / double(physics_steps));
}

}  // namespace

int main(int argc, char** argv) {
  options::ArgParser p("cubedagger-scoop-score",
                       "The scripted expert's and a random policy's scores on the scooping robot,\n"
                       "one line per seed, then the means and the physics cost per control step.");
  p.option("seeds", "N", "number of seeds", "10").option("steps", "N", "steps per episode", "1800");
  p.option("expert", "NAME",
           "phased (a phase machine), reactive (a function of the state with sharp switches) or "
           "field (a smooth function of the state)",
           "phased");
  p.option("balls", "LAYOUT",
           "where the balls start: around (the robot) or in-view (of the onboard camera)",
           "around");
  p.flag("rate", "label the target moved toward the expert's goal at the robot's speed limits");
  p.option("trace", "SEED", "print the expert's pose and decision every 10 steps of this seed");
  return options::run_main(p, argc, argv, [&] {
    const int seeds = int(p.get_int("seeds", 1, 100000));
    const int steps = int(p.get_int("steps", 1, 10000000));
    try {
      score_seeds(p, seeds, steps);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
    return 0;
  });
}
