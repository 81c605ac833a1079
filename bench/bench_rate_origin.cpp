// Rate control on the scooping robot: where should the teacher's target start each tick? Runs
// the teaching loop headless (as fast as possible) with a simulated operator driving the pose
// target by rate control, once with the target integrating on its own (RateOrigin::kOwn) and
// once from the last executed a^c (kExecuted), and prints for each:
//   - intent error: mean |label - expert's target| (how well the label says what the person
//     wants), overall and on the steps where the agent's share of a^c is at least half;
//   - label-follows-agent: on steps where the operator's puck is released and the agent had moved
//     the previous a^c more than 0.02 away from the previous label, the share of labels within
//     1e-6 of that a^c (a passive teacher labelling the agent's own motion);
//   - command jump: mean and max over steps of max_i |a^c_t - a^c_{t-1}|, a^c clipped to [-1, 1]
//     as the robot takes it (what the robot feels when authority moves);
//   - balls scooped per teaching episode.
// Usage: bench_rate_origin [episodes (default 4)] [steps per episode (default 900)] [seed]
//                          [method (default C3)] [DAgger's beta0 (default 0.5)]
// The agent needs authority for the origins to differ: C3 in a few episodes leaves it to the
// operator; DAgger with beta0 0.5 gives the agent half or more of a^c from the first step, and
// "Agent" all of it (the operator only labels).

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/teachers/simulated_human.hpp"

using namespace cubedagger;

namespace {

struct Result {
  double intent_error = 0, intent_error_agent = 0, follows_agent = 0, jump_mean = 0, jump_max = 0,
         score = 0;
  std::int64_t steps = 0, agent_steps = 0, released_steps = 0;
};

Result run(session::RateOrigin origin, int episodes, int steps, std::uint64_t seed,
           const std::string& method, double beta0) {
  scoop::ScoopConfig sc;
  sc.model_path = std::string(CUBEDAGGER_RESOURCE_DIR) + "/models/scoop.xml";
  sc.episode_steps = steps;
  auto robot = std::make_unique<scoop::ScoopRobot>(sc);
  const scoop::ScoopRobot* r = robot.get();
  teachers::SimulatedOperatorOptions oo;
  oo.control_period_s = r->control_period_s();
  oo.seed = seed;
  auto op = std::make_shared<teachers::SimulatedOperator>(std::make_shared<scoop::ScoopExpert>(*r),
                                                          scoop::kPoseDim, oo);
  session::RateControl rc;
  rc.speed = {0.5};
  rc.origin = origin;
  rc.period_s = r->control_period_s();
  auto teacher =
      std::make_unique<session::RateTeacher>(op, session::AxisMap::identity(scoop::kPoseDim), rc);
  teacher->set_before_act([op](const VecF& obs, const Vec& target) { op->observe(obs, target); });
  teacher->set_on_reset([op] { op->reset(); });
  session::SessionParts parts;
  parts.environment = std::move(robot);
  parts.teacher = std::move(teacher);
  EngineConfig ec;
  ec.policy.heads = 5;
  ec.policy.hidden = {64, 64};
  ec.method = MethodConfig::by_name(method);
  ec.method.dagger_beta0 = beta0;
  ec.seed = seed;
  session::LoopConfig lc;
  lc.rate_hz = 0;
  lc.seed = seed;
  lc.auto_episodes = episodes;
  session::TeachingLoop loop(std::move(parts), ec, lc);
  Result res;
  Vec prev, prev_label;
  loop.set_step_sink([&](const StepRecord& rec, const Vec& command, double) {
    const Vec intent = op->intent();
    const Vec& label = rec.expert_action;
    const double err = (label - intent).cwiseAbs().mean();
    res.intent_error += err;
    const int heads = int(rec.weights.size()) - 1;
    const double expert_share = heads > 0 ? rec.weights[heads] : 1.0;
    if (expert_share <= 0.5) {
      res.intent_error_agent += err;
      ++res.agent_steps;
    }
    if (prev.size() == command.size()) {
      // What the robot takes: the command clipped to the action range.
      const double jump = (command.cwiseMax(-1.0).cwiseMin(1.0) - prev.cwiseMax(-1.0).cwiseMin(1.0))
                              .cwiseAbs()
                              .maxCoeff();
      res.jump_mean += jump;
      res.jump_max = std::max(res.jump_max, jump);
      bool released = true;
      for (double a : op->latest().axes) released = released && a == 0.0;
      if (released && (prev - prev_label).cwiseAbs().maxCoeff() > 0.02) {
        ++res.released_steps;
        if ((label - prev).cwiseAbs().maxCoeff() < 1e-6) res.follows_agent += 1;
      }
    }
    prev = command;
    prev_label = label;
    ++res.steps;
  });
  loop.set_episode_sink([&](const session::EpisodeSummary& e) {
    if (!e.evaluation) res.score += e.score;
    prev.resize(0);
  });
  loop.start();
  loop.post(session::Command::kStartEpisode);
  loop.wait_finished(3600);
  loop.stop();
  if (res.steps > 0) {
    res.intent_error /= double(res.steps);
    res.jump_mean /= double(res.steps);
  }
  if (res.agent_steps > 0) res.intent_error_agent /= double(res.agent_steps);
  if (res.released_steps > 0) res.follows_agent /= double(res.released_steps);
  res.score /= episodes;
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 4;
  const int steps = argc > 2 ? std::atoi(argv[2]) : 900;
  const auto seed = argc > 3 ? std::uint64_t(std::atoll(argv[3])) : 1;
  const std::string method = argc > 4 ? argv[4] : "C3";
  const double beta0 = argc > 5 ? std::atof(argv[5]) : 0.5;
  if (episodes < 1 || steps < 1 || !(beta0 >= 0 && beta0 <= 1)) {
    std::fprintf(stderr,
                 "usage: bench_rate_origin [episodes >= 1] [steps >= 1] [seed] [method] "
                 "[beta0 in 0..1]\n");
    return 2;
  }
  std::printf(
      "scooping robot, %s%s, simulated operator (200 ms, noise 0.05, gain 4), speed 0.5/s, "
      "%d episodes x %d steps, seed %llu\n",
      method.c_str(), method == "DAgger" ? (" beta0 " + std::to_string(beta0)).c_str() : "",
      episodes, steps, static_cast<unsigned long long>(seed));
  std::printf("%-9s %12s %18s %14s %10s %10s %8s\n", "origin", "intent err", "intent err (agent)",
              "follows agent", "jump mean", "jump max", "balls");
  for (auto origin : {session::RateOrigin::kOwn, session::RateOrigin::kExecuted}) {
    const Result r = run(origin, episodes, steps, seed, method, beta0);
    std::printf(
        "%-9s %12.4f %18.4f %13.1f%% %10.4f %10.4f %8.2f   (%lld steps, %lld agent-led, "
        "%lld released while the agent led)\n",
        session::to_string(origin), r.intent_error, r.intent_error_agent, 100 * r.follows_agent,
        r.jump_mean, r.jump_max, r.score, static_cast<long long>(r.steps),
        static_cast<long long>(r.agent_steps), static_cast<long long>(r.released_steps));
  }
  return 0;
}
