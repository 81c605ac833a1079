#include "cubedagger/sim/ars.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <vector>

#include "cubedagger/random.hpp"
#include "cubedagger/sim/tasks.hpp"

namespace cubedagger::sim {
namespace {

/// Sums of observations and their squares (means and deviations for the normalisation).
struct RunningStats {
  Vec sum, sum_sq;
  double n = 0;
  explicit RunningStats(int dim) : sum(Vec::Zero(dim)), sum_sq(Vec::Zero(dim)) {}
  void add(const VecF& s) {
    const Vec d = s.cast<double>();
    sum += d;
    sum_sq += d.cwiseProduct(d);
    n += 1;
  }
  void merge(const RunningStats& o) {
    sum += o.sum;
    sum_sq += o.sum_sq;
    n += o.n;
  }
  Vec mean() const { return n > 0 ? Vec(sum / n) : Vec(Vec::Zero(sum.size())); }
  Vec stddev() const {
    if (n < 2) return Vec::Ones(sum.size());
    const Vec m = mean();
    return ((sum_sq / n) - m.cwiseProduct(m)).cwiseMax(0.0).cwiseSqrt().cwiseMax(1e-2);
  }
};

double rollout(Environment& env, const LinearPolicy& p, std::uint64_t seed, RunningStats* stats) {
  VecF obs;
  Vec a;
  env.reset(seed, obs);
  double score = 0;
  for (int t = 0; t < env.episode_steps(); ++t) {
    if (stats != nullptr) stats->add(obs);
    p.act(obs, a);
    const auto r = env.step(a, obs);
    score += r.reward;
    if (r.terminated) break;
  }
  return score;
}

}  // namespace

LinearPolicy train_ars(
    const std::string& task, const ArsOptions& o, const LinearPolicy& init,
    const std::function<void(const ArsProgress&, const LinearPolicy&)>& on_evaluation) {
  if (o.directions < 1 || o.top < 1 || o.top > o.directions || o.threads < 1 || o.eval_every < 1 ||
      o.eval_seeds < 1 || !(o.step > 0) || !(o.noise > 0)) {
    throw std::invalid_argument(
        "ARS: need directions >= top >= 1, threads, eval_every, eval_seeds >= 1, step, noise > 0");
  }
  if (o.minutes <= 0 && o.max_iterations <= 0) {
    throw std::invalid_argument("ARS: set a time bound (minutes) or an iteration bound");
  }
  std::vector<std::unique_ptr<Environment>> envs;
  for (int t = 0; t < o.threads; ++t) envs.push_back(make_task(task));
  const int ns = envs[0]->observation_dim(), na = envs[0]->action_dim();
  LinearPolicy policy = init;
  if (policy.mean.size() == 0) {
    policy.mean = Vec::Zero(ns);
    policy.stddev = Vec::Ones(ns);
    policy.weights = Mat::Zero(na, ns);
    policy.bias = Vec::Zero(na);
  } else if (policy.observation_dim() != ns || policy.action_dim() != na) {
    throw std::invalid_argument("ARS: the initial policy's sizes do not match task '" + task + "'");
  }
  const int np = na * ns + na;
  auto pack = [&](const LinearPolicy& p) {
    Vec th(np);
    for (int r = 0; r < na; ++r) th.segment(r * ns, ns) = p.weights.row(r).transpose();
    th.tail(na) = p.bias;
    return th;
  };
  auto unpack = [&](const Vec& th, LinearPolicy& p) {
    for (int r = 0; r < na; ++r) p.weights.row(r) = th.segment(r * ns, ns).transpose();
    p.bias = th.tail(na);
  };
  Vec theta = pack(policy);
  RunningStats stats(ns);
  Rng rng(o.seed);
  // Training episodes use seeds apart from the evaluation seeds 0 .. eval_seeds-1.
  std::uint64_t episode_seed = 1000 + Rng::derive(o.seed, 1) % 1000000;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed_min = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 60.0;
  };
  LinearPolicy best = policy;
  double best_eval = -1e300;
  long total_steps = 0;
  for (int iter = 0;; ++iter) {
    if (o.max_iterations > 0 && iter >= o.max_iterations) break;
    if (o.minutes > 0 && elapsed_min() >= o.minutes) break;
    std::vector<Vec> deltas(o.directions, Vec(np));
    for (auto& d : deltas) {
      for (int j = 0; j < np; ++j) d[j] = rng.normal();
    }
    std::vector<double> r_plus(o.directions), r_minus(o.directions);
    std::vector<RunningStats> thread_stats(o.threads, RunningStats(ns));
    std::atomic<int> job{0};
    const std::uint64_t base_seed = episode_seed;
    episode_seed += o.directions;
    // Both signs of a direction run on the same episode seed (common random numbers).
    auto worker = [&](int w) {
      LinearPolicy p = policy;
      for (int k; (k = job.fetch_add(1)) < 2 * o.directions;) {
        const int dir = k / 2;
        const double sign = (k % 2 == 0) ? 1.0 : -1.0;
        unpack(theta + sign * o.noise * deltas[dir], p);
        const double r = rollout(*envs[w], p, base_seed + dir, &thread_stats[w]);
        (sign > 0 ? r_plus : r_minus)[dir] = r;
      }
    };
    std::vector<std::thread> pool;
    for (int w = 1; w < o.threads; ++w) pool.emplace_back(worker, w);
    worker(0);
    for (auto& th : pool) th.join();
    for (auto& s : thread_stats) {
      total_steps += static_cast<long>(s.n);
      stats.merge(s);
    }
    std::vector<int> order(o.directions);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return std::max(r_plus[a], r_minus[a]) > std::max(r_plus[b], r_minus[b]);
    });
    double mean = 0, sq = 0;
    for (int i = 0; i < o.top; ++i) mean += r_plus[order[i]] + r_minus[order[i]];
    mean /= 2 * o.top;
    for (int i = 0; i < o.top; ++i) {
      sq += std::pow(r_plus[order[i]] - mean, 2) + std::pow(r_minus[order[i]] - mean, 2);
    }
    const double sigma_r = std::max(std::sqrt(sq / (2 * o.top)), 1e-6);
    Vec update = Vec::Zero(np);
    for (int i = 0; i < o.top; ++i) {
      update += (r_plus[order[i]] - r_minus[order[i]]) * deltas[order[i]];
    }
    theta += o.step / (o.top * sigma_r) * update;
    // The normalisation follows the data seen so far (V2).
    policy.mean = stats.mean();
    policy.stddev = stats.stddev();
    unpack(theta, policy);
    const bool last = (o.max_iterations > 0 && iter + 1 >= o.max_iterations);
    if (iter % o.eval_every == 0 || last) {
      double eval = 0;
      for (int s = 0; s < o.eval_seeds; ++s) {
        eval += rollout(*envs[0], policy, static_cast<std::uint64_t>(s), nullptr);
      }
      eval /= o.eval_seeds;
      ArsProgress progress;
      progress.iteration = iter;
      progress.minutes = elapsed_min();
      progress.steps = total_steps;
      progress.evaluation = eval;
      progress.best = eval > best_eval;
      progress.top_reward = std::max(r_plus[order[0]], r_minus[order[0]]);
      if (progress.best) {
        best_eval = eval;
        best = policy;
      }
      if (on_evaluation) on_evaluation(progress, policy);
    }
  }
  return best;
}

}  // namespace cubedagger::sim
