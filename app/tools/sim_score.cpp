// cubedagger-sim-score: each simulated expert's score (sum of rewards per episode) over seeds,
// next to a uniformly random policy. Prints the table of docs/tasks.md.
//
//   cubedagger-sim-score [--task NAME] [--seeds N] [--disturb] [--verbose]
//
// --disturb applies the paper's disturbance (5 % per dimension and step) to the expert's action.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "cubedagger/options/options.hpp"
#include "cubedagger/random.hpp"
#include "cubedagger/sim/disturbance.hpp"
#include "cubedagger/sim/tasks.hpp"

namespace {

struct Stats {
  double mean = 0, min = 0, max = 0, std = 0;
};

Stats stats_of(const std::vector<double>& v) {
  Stats s;
  s.min = s.max = v.front();
  for (double x : v) {
    s.mean += x;
    s.min = std::min(s.min, x);
    s.max = std::max(s.max, x);
  }
  s.mean /= static_cast<double>(v.size());
  for (double x : v) s.std += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(s.std / static_cast<double>(v.size()));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace cubedagger;
  options::ArgParser p("cubedagger-sim-score",
                       "Scores the simulated tasks' experts and a random policy over seeds, as a\n"
                       "Markdown table.");
  p.option("task", "NAME", "one task (default: every task)")
      .option("seeds", "N", "number of seeds", "21")
      .flag("disturb", "apply the paper's disturbance (5 % per dimension and step) to the expert")
      .flag("verbose", "one line per episode");
  return options::run_main(p, argc, argv, [&] {
    std::vector<std::string> tasks = sim::task_names();
    if (p.given("task")) tasks = {p.get("task")};
    const int seeds = int(p.get_int("seeds", 1, 100000));
    const bool disturb = p.flag_set("disturb");
    const bool verbose = p.flag_set("verbose");
    try {
      std::printf(
          "| task | steps | expert mean | expert min | expert max | expert std | random mean |"
          " expert steps/s (wall) |\n|---|---|---|---|---|---|---|---|\n");
      for (const auto& name : tasks) {
        auto env = sim::make_task(name);
        auto expert = sim::make_expert(name);
        std::vector<double> expert_scores, random_scores;
        VecF obs;
        Vec action(env->action_dim());
        std::int64_t steps = 0;
        double seconds = 0;
        for (int seed = 0; seed < seeds; ++seed) {
          for (int pass = 0; pass < 2; ++pass) {
            const bool use_expert = pass == 0;
            env->reset(static_cast<std::uint64_t>(seed), obs);
            expert->reset();
            Rng rng(Rng::derive(static_cast<std::uint64_t>(seed), 77));
            double score = 0;
            const auto t0 = std::chrono::steady_clock::now();
            int t = 0;
            for (; t < env->episode_steps(); ++t) {
              if (use_expert) {
                expert->act(obs, action);
                if (disturb) sim::apply_disturbance(*env, action, rng);
              } else {
                for (int i = 0; i < action.size(); ++i) action[i] = rng.uniform(-1.0, 1.0);
              }
              const auto r = env->step(action, obs);
              score += r.reward;
              if (r.terminated) break;
            }
            if (use_expert) {
              seconds +=
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
              steps += t + (t < env->episode_steps() ? 1 : 0);
              expert_scores.push_back(score);
              if (verbose)
                std::fprintf(stderr, "%s seed %d: %.2f (%d steps)\n", name.c_str(), seed, score, t);
            } else {
              random_scores.push_back(score);
            }
          }
        }
        const Stats e = stats_of(expert_scores);
        const Stats r = stats_of(random_scores);
        std::printf("| %s | %d | %.1f | %.1f | %.1f | %.1f | %.1f | %.0f |\n", name.c_str(),
                    env->episode_steps(), e.mean, e.min, e.max, e.std, r.mean,
                    static_cast<double>(steps) / seconds);
        std::fflush(stdout);
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cubedagger-sim-score: %s\n", e.what());
      return 1;
    }
    return 0;
  });
}
