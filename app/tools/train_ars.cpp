// cubedagger-sim-ars: trains a linear expert for a simulated task by augmented random search
// (ARS V2-t, cubedagger/sim/ars.hpp), bounded by wall-clock time, and writes the best policy
// found (by a deterministic evaluation on seeds 0-4) to a weight file read by make_expert().
//
//   cubedagger-sim-ars --task NAME --out FILE [--minutes M] [--iterations N] [--threads T]
//                      [--directions N] [--top B] [--step ALPHA] [--noise NU] [--seed S]
//                      [--init FILE]

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <string>

#include "cubedagger/options/options.hpp"
#include "cubedagger/sim/ars.hpp"

int main(int argc, char** argv) {
  using namespace cubedagger;
  const sim::ArsOptions d;
  options::ArgParser p("cubedagger-sim-ars",
                       "Trains a linear expert for a simulated task by augmented random search,\n"
                       "saving the best policy so far after each evaluation.");
  p.option("task", "NAME", "the task", "", true)
      .option("out", "FILE", "where the best policy is written", "", true)
      .option("init", "FILE", "start from this linear policy (default: zero)")
      .option("minutes", "M", "wall-clock bound (0: none)", "15")
      .option("iterations", "N", "iteration bound (0: none)", "0")
      .option("threads", "T", "worker threads", "2")
      .option("directions", "N", "perturbation directions per iteration",
              std::to_string(d.directions))
      .option("top", "B", "best directions used in the update", std::to_string(d.top))
      .option("step", "ALPHA", "step size", "0.02")
      .option("noise", "NU", "perturbation scale", "0.03")
      .option("seed", "S", "seed of the directions and episodes", std::to_string(d.seed));
  return options::run_main(p, argc, argv, [&] {
    const std::string task = p.get("task"), out = p.get("out"), init = p.get("init");
    sim::ArsOptions o;
    o.minutes = p.get_double("minutes", 0, 1e9);
    o.max_iterations = int(p.get_int("iterations", 0, 1000000000));
    o.threads = int(p.get_int("threads", 1, 1024));
    o.directions = int(p.get_int("directions", 1, 1000000));
    o.top = int(p.get_int("top", 1, o.directions));
    o.step = p.get_double("step", 0, 1e9);
    o.noise = p.get_double("noise", 0, 1e9);
    o.seed = std::uint64_t(p.get_int("seed", 0, std::numeric_limits<long long>::max()));
    try {
      const sim::LinearPolicy start =
          init.empty() ? sim::LinearPolicy{} : sim::LinearPolicy::load(init);
      double best = -1e300;
      sim::train_ars(
          task, o, start, [&](const sim::ArsProgress& r, const sim::LinearPolicy& policy) {
            if (r.best) {
              best = r.evaluation;
              policy.save(out);  // keep the best so far on disk: the run may be stopped at any time
            }
            std::printf("iter %4d  %6.1f min  steps %9ld  eval %9.2f%s  top %9.2f\n", r.iteration,
                        r.minutes, r.steps, r.evaluation, r.best ? " (saved)" : "", r.top_reward);
            std::fflush(stdout);
          });
      std::printf("best evaluation %.2f written to %s\n", best, out.c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cubedagger-sim-ars: %s\n", e.what());
      return 1;
    }
    return 0;
  });
}
