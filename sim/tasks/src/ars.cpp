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

void check_options(const ArsOptions& o) {
  if (o.directions < 1 || o.top < 1 || o.top > o.directions || o.threads < 1 || o.eval_every < 1 ||
      o.eval_seeds < 1 || !(o.step > 0) || !(o.noise > 0)) {
    throw std::invalid_argument(
        "ARS: need directions >= top >= 1, threads, eval_every, eval_seeds >= 1, step, noise > 0");
  }
  if (o.minutes <= 0 && o.max_iterations <= 0) {
    throw std::invalid_argument("ARS: set a time bound (minutes) or an iteration bound");
  }
}

// `init`, or a zero policy with identity normalisation when `init` is empty.
LinearPolicy initial_policy(const LinearPolicy& init, int ns, int na, const std::string& task) {
  LinearPolicy policy = init;
  if (policy.mean.size() == 0) {
    policy.mean = Vec::Zero(ns);
    policy.stddev = Vec::Ones(ns);
    policy.weights = Mat::Zero(na, ns);
    policy.bias = Vec::Zero(na);
  } else if (policy.observation_dim() != ns || policy.action_dim() != na) {
    throw std::invalid_argument("ARS: the initial policy's sizes do not match task '" + task + "'");
  }
  return policy;
}

// The policy's parameters as one vector theta: the weights row by row, then the bias.
Vec pack(const LinearPolicy& p, int ns, int na) {
  Vec th(na * ns + na);
  for (int r = 0; r < na; ++r) th.segment(r * ns, ns) = p.weights.row(r).transpose();
  th.tail(na) = p.bias;
  return th;
}

void unpack(const Vec& th, int ns, int na, LinearPolicy& p) {
  for (int r = 0; r < na; ++r) p.weights.row(r) = th.segment(r * ns, ns).transpose();
  p.bias = th.tail(na);
}

// An iteration's random directions, each of np standard normals.
std::vector<Vec> sample_directions(Rng& rng, int directions, int np) {
  std::vector<Vec> deltas(directions, Vec(np));
  for (auto& d : deltas) {
    for (int j = 0; j < np; ++j) d[j] = rng.normal();
  }
  return deltas;
}

// The returns of theta + noise * delta and theta - noise * delta for every direction.
struct DirectionReturns {
  std::vector<double> plus, minus;
};

// Runs both signs of every direction over the threads' environments, both on the same episode
// seed (common random numbers); each thread's observations are added to `stats` and its steps
// to `total_steps`.
DirectionReturns explore(std::vector<std::unique_ptr<Environment>>& envs,
                         const LinearPolicy& policy, const Vec& theta,
                         const std::vector<Vec>& deltas, std::uint64_t base_seed,
                         const ArsOptions& o, RunningStats& stats, long& total_steps) {
  const int ns = policy.observation_dim(), na = policy.action_dim();
  DirectionReturns r{std::vector<double>(o.directions), std::vector<double>(o.directions)};
  std::vector<RunningStats> thread_stats(o.threads, RunningStats(ns));
  std::atomic<int> job{0};
  auto worker = [&](int w) {
    LinearPolicy p = policy;
    for (int k; (k = job.fetch_add(1)) < 2 * o.directions;) {
      const int dir = k / 2;
      const double sign = (k % 2 == 0) ? 1.0 : -1.0;
      unpack(theta + sign * o.noise * deltas[dir], ns, na, p);
      const double ret = rollout(*envs[w], p, base_seed + dir, &thread_stats[w]);
      (sign > 0 ? r.plus : r.minus)[dir] = ret;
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
  return r;
}

// The directions, best first by the better of their two returns.
std::vector<int> rank_directions(const DirectionReturns& r, int directions) {
  std::vector<int> order(directions);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return std::max(r.plus[a], r.minus[a]) > std::max(r.plus[b], r.minus[b]);
  });
  return order;
}

// The ARS step on theta over the top directions, scaled by their returns' deviation.
void ars_update(Vec& theta, const DirectionReturns& r, const std::vector<int>& order,
                const std::vector<Vec>& deltas, const ArsOptions& o) {
  double mean = 0, sq = 0;
  for (int i = 0; i < o.top; ++i) mean += r.plus[order[i]] + r.minus[order[i]];
  mean /= 2 * o.top;
  for (int i = 0; i < o.top; ++i) {
    sq += std::pow(r.plus[order[i]] - mean, 2) + std::pow(r.minus[order[i]] - mean, 2);
  }
  const double sigma_r = std::max(std::sqrt(sq / (2 * o.top)), 1e-6);
  Vec update = Vec::Zero(theta.size());
  for (int i = 0; i < o.top; ++i) {
    update += (r.plus[order[i]] - r.minus[order[i]]) * deltas[order[i]];
  }
  theta += o.step / (o.top * sigma_r) * update;
}

// The policy's mean score on the evaluation seeds 0 .. eval_seeds-1.
double evaluate(Environment& env, const LinearPolicy& policy, int eval_seeds) {
  double eval = 0;
  for (int s = 0; s < eval_seeds; ++s) {
    eval += rollout(env, policy, static_cast<std::uint64_t>(s), nullptr);
  }
  eval /= eval_seeds;
  return eval;
}

}  // namespace

LinearPolicy train_ars(
    const std::string& task, const ArsOptions& o, const LinearPolicy& init,
    const std::function<void(const ArsProgress&, const LinearPolicy&)>& on_evaluation) {
  check_options(o);
  std::vector<std::unique_ptr<Environment>> envs;
  for (int t = 0; t < o.threads; ++t) envs.push_back(make_task(task));
  const int ns = envs[0]->observation_dim(), na = envs[0]->action_dim();
  LinearPolicy policy = initial_policy(init, ns, na, task);
  const int np = na * ns + na;
  Vec theta = pack(policy, ns, na);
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
    const std::vector<Vec> deltas = sample_directions(rng, o.directions, np);
    const std::uint64_t base_seed = episode_seed;
    episode_seed += o.directions;
    const DirectionReturns r =
        explore(envs, policy, theta, deltas, base_seed, o, stats, total_steps);
    const std::vector<int> order = rank_directions(r, o.directions);
    ars_update(theta, r, order, deltas, o);
    // The normalisation follows the data seen so far (V2).
    policy.mean = stats.mean();
    policy.stddev = stats.stddev();
    unpack(theta, ns, na, policy);
    const bool last = (o.max_iterations > 0 && iter + 1 >= o.max_iterations);
    if (iter % o.eval_every == 0 || last) {
      ArsProgress progress;
      progress.evaluation = evaluate(*envs[0], policy, o.eval_seeds);
      progress.iteration = iter;
      progress.minutes = elapsed_min();
      progress.steps = total_steps;
      progress.best = progress.evaluation > best_eval;
      progress.top_reward = std::max(r.plus[order[0]], r.minus[order[0]]);
      if (progress.best) {
        best_eval = progress.evaluation;
        best = policy;
      }
      if (on_evaluation) on_evaluation(progress, policy);
    }
  }
  return best;
}

}  // namespace cubedagger::sim
