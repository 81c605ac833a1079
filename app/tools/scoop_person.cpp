// cubedagger-scoop-person: the simulated person (docs/person.md) alone at the scooping robot, in
// full control or with a co-pilot that adds red or white deviations to its executed action, and
// the teacher-alone criteria it must meet before it teaches (--criteria).
//   cubedagger-scoop-person [--criteria] [--episodes N] [--steps N] [--seed S]
//                           [--balls around|in-view] [--action rate|target]
//                           [--copilot none|red|white] [--deviation X]
//                           [--teacher person|expert] [--compare] [--trace E]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cubedagger/noise.hpp"
#include "cubedagger/options/options.hpp"
#include "cubedagger/random.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/teachers/scoop_person.hpp"

using namespace cubedagger;

namespace {

constexpr std::uint64_t kEpisodeStream = 0x7065'7273'6570'0000ULL;  // "persep"
constexpr std::uint64_t kCopilotStream = 0x7065'7273'636f'0000ULL;  // "persco"
constexpr std::uint64_t kPersonStream = 0x7065'7273'6f6e'0000ULL;   // "person"
constexpr double kPi = 3.14159265358979323846;
constexpr double kRedTimeConstant_s = 3.0;  // the engine's red noise (MethodConfig)

struct Setting {
  std::string copilot = "none";  // none, red, white
  double deviation = 0;          // mean |executed - label| the co-pilot aims at
};

struct Outcome {
  std::vector<int> scores;  // balls counted: each held in the net, lifted, for 10 steps
  std::vector<int> at_end;  // balls inside the net at the episode's last step
  double deviation = 0;     // measured mean |executed - label| over steps and axes
};

// Adds to the person's label the deviation an agent's share of a^c would: AR(1) red noise of the
// engine's T = 3 s or white noise, scaled to a mean |deviation| per axis; "none" adds nothing.
class Copilot {
 public:
  Copilot(const Setting& s, double period_s)
      : on_(s.copilot != "none"),
        gamma_(s.copilot == "red"
                   ? NoiseConfig{NoiseKind::kRed, period_s, kRedTimeConstant_s}.gamma()
                   : 0.0),
        sigma_(s.deviation * std::sqrt(kPi / 2)),  // E|N(0, sigma)| = sigma sqrt(2 / pi)
        d_(Vec::Zero(scoop::kPoseDim)) {}
  void reset(std::uint64_t seed, int episode) {
    rng_ = Rng(Rng::derive(Rng::derive(seed, kCopilotStream), std::uint64_t(episode)));
    first_ = true;
  }
  void apply(const Vec& label, Vec& executed) {
    executed = label;
    if (!on_) return;
    for (int i = 0; i < scoop::kPoseDim; ++i) {
      const double n = rng_.normal();
      d_[i] = first_ ? n : gamma_ * d_[i] + std::sqrt(1 - gamma_ * gamma_) * n;
      executed[i] = std::clamp(label[i] + sigma_ * d_[i], -1.0, 1.0);
    }
    first_ = false;
    sum_ += (executed - label).cwiseAbs().sum();
    n_ += scoop::kPoseDim;
  }
  double mean_deviation() const { return n_ > 0 ? sum_ / double(n_) : 0.0; }

 private:
  bool on_;
  double gamma_, sigma_;
  Vec d_;
  Rng rng_{0};
  bool first_ = true;
  double sum_ = 0;
  long long n_ = 0;
};

Outcome run(const Setting& s, scoop::ScoopConfig cfg, int episodes, std::uint64_t seed,
            teachers::PersonOptions po, bool expert_teaches) {
  scoop::ScoopRobot robot(cfg);
  po.seed = Rng::derive(seed, kPersonStream);
  std::unique_ptr<Expert> teacher;
  if (expert_teaches)
    teacher = scoop::make_scoop_expert(scoop::ScoopExpertKind::kField, robot, true);
  else
    teacher = std::make_unique<teachers::PersonTeacher>(robot, po);
  Expert& person = *teacher;
  Copilot copilot(s, robot.control_period_s());
  Outcome out;
  VecF obs;
  Vec label(scoop::kPoseDim), executed(scoop::kPoseDim);
  for (int e = 0; e < episodes; ++e) {
    robot.reset(Rng::derive(Rng::derive(seed, kEpisodeStream), std::uint64_t(e)), obs);
    person.reset();
    copilot.reset(seed, e);
    for (int t = 0; t < cfg.episode_steps; ++t) {
      person.act(obs, label);
      copilot.apply(label, executed);
      robot.step(executed, obs);
    }
    out.scores.push_back(robot.score());
    const scoop::PrivilegedObservation o = robot.privileged();
    out.at_end.push_back(int(std::count(o.in_net.begin(), o.in_net.end(), true)));
  }
  out.deviation = copilot.mean_deviation();
  return out;
}

struct Row {
  Setting setting;
  Outcome outcome;
  int all_three = 0;
  double mean = 0;
  bool pass = false;
  std::string criterion;
};

Row evaluate(const Setting& s, const scoop::ScoopConfig& cfg, int episodes, std::uint64_t seed,
             const teachers::PersonOptions& po, bool expert_teaches) {
  Row r;
  r.setting = s;
  r.outcome = run(s, cfg, episodes, seed, po, expert_teaches);
  for (int v : r.outcome.scores) {
    r.all_three += v == scoop::kBalls ? 1 : 0;
    r.mean += v;
  }
  r.mean /= double(episodes);
  if (s.copilot == "none") {
    // (a) all three balls in at least 9 of 10 episodes.
    r.pass = 10 * r.all_three >= 9 * episodes;
    r.criterion = "(a) all three in >= 90 % of episodes";
  } else {
    r.pass = r.mean >= 2.5;  // (b)
    r.criterion = "(b) mean balls >= 2.5";
  }
  return r;
}

void print(const Row& r) {
  std::string scores, at_end;
  for (int v : r.outcome.scores) scores += std::to_string(v);
  for (int v : r.outcome.at_end) at_end += std::to_string(v);
  char label[64];
  if (r.setting.copilot == "none")
    std::snprintf(label, sizeof label, "full control");
  else
    std::snprintf(label, sizeof label, "co-pilot %s %.2f", r.setting.copilot.c_str(),
                  r.setting.deviation);
  std::printf("| %-20s | %s | %2d of %2zu | %.2f | %.3f | %s | %s | %s |\n", label, scores.c_str(),
              r.all_three, r.outcome.scores.size(), r.mean, r.outcome.deviation,
              r.criterion.c_str(), r.pass ? "pass" : "FAIL", at_end.c_str());
}

// The person in full control (or with --copilot, beside it) and, on every state it reaches, the
// field expert's rate label on the true state (docs/person.md, "Where the person and the expert
// part"): per expert decision and pose axis, the mean label, the mean deflection and how often they
// differ by more than 0.5. With --trace E, every step of episode E (from 0) as CSV instead.
using Decision = scoop::ReactiveScoopExpert::Decision;
constexpr const char* kDecisionNames[] = {"sweep", "lower", "raise", "travel", "done"};
constexpr const char* kAxisNames[] = {"x", "y", "z", "roll", "pitch", "yaw"};

struct Tally {
  long long n = 0;
  std::array<double, scoop::kPoseDim> label{}, person{}, gap{}, far{};
};

void print_trace_row(int t, Decision expert, const teachers::ScoopPerson& person,
                     const scoop::ScoopRobot& robot, const Vec& label) {
  const Vec pose = robot.torso_pose();
  std::printf("%d,%s,%s,%d", t, kDecisionNames[int(expert)], kDecisionNames[int(person.decision())],
              robot.score());
  for (int i : {0, 1, 2, 4, 5}) std::printf(",%.4f", pose[i]);
  for (int i : {0, 1, 2, 4, 5}) std::printf(",%.4f", person.goal()[i]);
  for (int i : {0, 1, 2, 4, 5}) std::printf(",%.3f", label[i]);
  for (int i : {0, 1, 2, 4, 5}) std::printf(",%.3f", person.deflection()[i]);
  for (int i : {0, 1, 2, 4, 5}) std::printf(",%.4f", person.estimate().pose[i]);
  std::printf("\n");
}

int compare(scoop::ScoopConfig cfg, int episodes, std::uint64_t seed, teachers::PersonOptions po,
            int trace, const Setting& setting) {
  scoop::ScoopRobot robot(cfg);
  Copilot copilot(setting, robot.control_period_s());
  po.seed = Rng::derive(seed, kPersonStream);
  teachers::PersonTeacher person(robot, po);
  auto expert = scoop::make_scoop_expert(scoop::ScoopExpertKind::kField, robot, true);
  std::array<Tally, 5> tally{};
  VecF obs;
  Vec label(scoop::kPoseDim), u(scoop::kPoseDim), executed(scoop::kPoseDim);
  std::string scores;
  std::array<double, scoop::kPoseDim> est_sq{};  // squared error of the estimated present pose
  double ball_sq = 0;                            // and of the balls' positions
  long long est_n = 0;
  if (trace >= 0)
    std::printf(
        "step,expert,person,score,x,y,z,pitch,yaw,goal_x,goal_y,goal_z,goal_pitch,goal_yaw,"
        "label_x,label_y,label_z,label_pitch,label_yaw,u_x,u_y,u_z,u_pitch,u_yaw,est_x,est_y,est_z,"
        "est_pitch,est_yaw\n");
  for (int e = trace >= 0 ? trace : 0; e < (trace >= 0 ? trace + 1 : episodes); ++e) {
    robot.reset(Rng::derive(Rng::derive(seed, kEpisodeStream), std::uint64_t(e)), obs);
    person.reset();
    expert->reset();
    copilot.reset(seed, e);
    for (int t = 0; t < cfg.episode_steps; ++t) {
      Decision d{};
      scoop::ReactiveScoopExpert::field_target(robot.privileged(), robot, &d);
      expert->act(obs, label);
      person.act(obs, u);
      copilot.apply(u, executed);
      if (trace >= 0) print_trace_row(t, d, person.person(), robot, label);
      Tally& k = tally[std::size_t(d)];
      ++k.n;
      for (int i = 0; i < scoop::kPoseDim; ++i) {
        k.label[std::size_t(i)] += label[i];
        k.person[std::size_t(i)] += u[i];
        k.gap[std::size_t(i)] += std::abs(label[i] - u[i]);
        k.far[std::size_t(i)] += std::abs(label[i] - u[i]) > 0.5 ? 1 : 0;
      }
      if (t <= person.person().delay_steps()) {  // nothing seen yet, nothing estimated
        robot.step(executed, obs);
        continue;
      }
      const teachers::Percept truth = teachers::percept_of(robot);
      const teachers::Percept& seen = person.person().estimate();
      for (int i = 0; i < scoop::kPoseDim; ++i)
        est_sq[std::size_t(i)] += (seen.pose[i] - truth.pose[i]) * (seen.pose[i] - truth.pose[i]);
      for (int b = 0; b < scoop::kBalls; ++b)
        ball_sq += (seen.balls[std::size_t(b)] - truth.balls[std::size_t(b)]).squaredNorm() / 3;
      ++est_n;
      robot.step(executed, obs);
    }
    scores += std::to_string(robot.score());
  }
  if (trace >= 0) return 0;
  std::printf("balls per episode: %s\nRMS error of the estimated present:", scores.c_str());
  for (int i : {0, 1, 2, 4, 5})
    std::printf(" %s %.4f", kAxisNames[i], std::sqrt(est_sq[std::size_t(i)] / double(est_n)));
  std::printf(", balls %.4f (m, rad)\n\n", std::sqrt(ball_sq / double(est_n * scoop::kBalls)));
  std::printf(
      "| expert's decision | share of steps | axis | mean label | mean deflection | mean "
      "abs(label - deflection) | share differing by > 0.5 |\n|---|---|---|---|---|---|---|\n");
  long long total = 0;
  for (const Tally& k : tally) total += k.n;
  for (std::size_t d = 0; d < tally.size(); ++d) {
    const Tally& k = tally[d];
    if (k.n == 0) continue;
    for (int i : {0, 1, 2, 4, 5}) {
      const auto a = std::size_t(i);
      const double n = double(k.n);
      std::printf("| %s | %.3f | %s | %+.3f | %+.3f | %.3f | %.3f |\n", kDecisionNames[d],
                  n / double(total), kAxisNames[i], k.label[a] / n, k.person[a] / n, k.gap[a] / n,
                  k.far[a] / n);
    }
  }
  return 0;
}

// The program's options: the run's, the diagnosis's and the model's registered variants.
void add_options(options::ArgParser& p) {
  p.option("episodes", "N", "episodes per setting", "10")
      .option("steps", "N", "control steps per episode (30 Hz)", "1800")
      .option("seed", "S", "seed of the episodes, the person's noise and the co-pilot's", "1")
      .option("balls", "LAYOUT", "around or in-view (the confirmatory protocol's)", "in-view")
      .option("action", "KIND", "rate (the protocol's) or target", "rate")
      .option("copilot", "KIND", "none, red or white", "none")
      .option("teacher", "NAME",
              "person, or expert (the field expert with rate labels, on the true state)", "person")
      .option("deviation", "X", "the co-pilot's mean |deviation| per axis", "0.1");
  p.flag("criteria", "run the five settings of the teacher-alone criteria and print the verdict");
  p.flag("compare",
         "the person in full control beside the field expert's rate label on the same states: "
         "per expert decision and axis, mean label, mean deflection and their gap");
  p.option("trace", "E", "every step of episode E (from 0) beside the expert's label, as CSV",
           "-1");
  // Diagnosis only (docs/person.md): the criteria are measured with the defaults.
  p.option("observation-noise", "X", "the observation noise ratio rho_y (diagnosis)", "0.01")
      .option("motor-noise", "X", "the motor noise ratio rho_u (diagnosis)", "0.003")
      .option("delay-ms", "MS", "the perceptual delay (diagnosis)", "200")
      .option("tolerance-m", "M", "the dead zone of position errors (diagnosis)", "0.02")
      .option("tolerance-rad", "RAD", "the dead zone of angle errors (diagnosis)", "0.0105");
  // The model's registered variants (docs/person.md, changes 3 and 4), allowed with --criteria.
  p.option("predictor", "KIND",
           "internal-model (changes 3, 5), optimal-control (change 8) or constant-velocity (as "
           "registered)",
           "internal-model")
      .option("press-speed", "M/S", "the sweep stroke's press (change 4; 0: none)", "0.51")
      .option("carry", "0|1", "a ball in the net moves with it over the delay (change 6)", "1")
      .option("cancel", "0|1", "the control law cancels the estimated disturbance (change 7)", "0");
}

// --steps, --balls and --action.
scoop::ScoopConfig scoop_config(const options::ArgParser& p) {
  scoop::ScoopConfig cfg;
  cfg.episode_steps = int(p.get_int("steps", 1, 10000000));
  try {
    cfg.balls = scoop::ball_layout_from_string(p.get("balls"));
  } catch (const std::invalid_argument& e) {
    throw options::UsageError(std::string("--balls: ") + e.what());
  }
  cfg.action = p.get_choice("action", {"rate", "target"}) == "rate"
                   ? scoop::ScoopActionMode::kRate
                   : scoop::ScoopActionMode::kTarget;
  return cfg;
}

// The person's parameters (diagnosis) and registered variants.
teachers::PersonOptions person_options(const options::ArgParser& p) {
  teachers::PersonOptions po;
  po.observation_noise_ratio = p.get_double("observation-noise", 0, 100);
  po.motor_noise_ratio = p.get_double("motor-noise", 0, 100);
  po.delay_ms = p.get_double("delay-ms", 0, 10000);
  po.tolerance_m = p.get_double("tolerance-m", 0, 1);
  po.tolerance_rad = p.get_double("tolerance-rad", 0, 3);
  po.predictor = teachers::person_predictor_from_string(
      p.get_choice("predictor", {"internal-model", "constant-velocity", "optimal-control"}));
  po.press_speed_m_s = p.get_double("press-speed", 0, 10);
  po.carry_balls = p.get_int("carry", 0, 1) == 1;
  po.cancel_disturbance = p.get_int("cancel", 0, 1) == 1;
  return po;
}

// --criteria measures the person of docs/person.md: its parameters must be the defaults.
void check_criteria_person(const options::ArgParser& p, const teachers::PersonOptions& po) {
  const bool defaults =
      po.tolerance_m == teachers::PersonOptions{}.tolerance_m &&
      po.tolerance_rad == teachers::PersonOptions{}.tolerance_rad &&
      po.observation_noise_ratio == teachers::PersonOptions{}.observation_noise_ratio &&
      po.motor_noise_ratio == teachers::PersonOptions{}.motor_noise_ratio &&
      po.delay_ms == teachers::PersonOptions{}.delay_ms;
  if (p.flag_set("criteria") && !defaults)
    throw options::UsageError(
        "--criteria measures the person of docs/person.md: leave its parameters at their "
        "defaults (the other options are for diagnosis)");
}

// --copilot and --deviation.
Setting copilot_setting(const options::ArgParser& p) {
  return {p.get_choice("copilot", {"none", "red", "white"}), p.get_double("deviation", 0, 10)};
}

// The settings run: the criteria's five, or the one --copilot and --deviation give.
std::vector<Setting> settings_to_run(const options::ArgParser& p) {
  if (p.flag_set("criteria"))
    return {{"none", 0}, {"red", 0.1}, {"red", 0.25}, {"white", 0.1}, {"white", 0.25}};
  return {copilot_setting(p)};
}

// One table row per setting, then the verdict; 0 when every criterion is met, 2 when not.
int run_settings(const options::ArgParser& p, const std::vector<Setting>& settings,
                 const scoop::ScoopConfig& cfg, int episodes, std::uint64_t seed,
                 const teachers::PersonOptions& po, bool expert_teaches) {
  const auto t0 = std::chrono::steady_clock::now();
  std::printf(
      "| setting | balls per episode | all three | mean balls | mean |a^c - a| | "
      "criterion | | in the net at the end |\n|---|---|---|---|---|---|---|---|\n");
  bool all = true;
  for (const Setting& s : settings) {
    const Row r = evaluate(s, cfg, episodes, seed, po, expert_teaches);
    print(r);
    std::fflush(stdout);
    all = all && r.pass;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "\n%s (balls %s, actions %s, %d episodes of %d steps, seed %llu; predictor %s, press "
      "%.2f m/s, carry %d, cancel %d; %.0f s)\n",
      all ? "all criteria met" : "criteria NOT met", p.get("balls").c_str(),
      p.get("action").c_str(), episodes, cfg.episode_steps, static_cast<unsigned long long>(seed),
      teachers::to_string(po.predictor), po.press_speed_m_s, po.carry_balls ? 1 : 0,
      po.cancel_disturbance ? 1 : 0, wall);
  return all ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  options::ArgParser p(
      "cubedagger-scoop-person",
      "The simulated person (docs/person.md) alone at the scooping robot: per episode the balls\n"
      "scooped, in full control or with a co-pilot adding red (AR(1), T = 3 s) or white\n"
      "deviations to its executed action. --criteria runs the teacher-alone criteria: full\n"
      "control, and red and white at mean |deviation| 0.1 and 0.25.");
  add_options(p);
  return options::run_main(p, argc, argv, [&] {
    const int episodes = int(p.get_int("episodes", 1, 100000));
    const auto seed = std::uint64_t(p.get_int("seed", 0, (1LL << 62)));
    const scoop::ScoopConfig cfg = scoop_config(p);
    const teachers::PersonOptions po = person_options(p);
    check_criteria_person(p, po);
    const int trace = int(p.get_int("trace", -1, episodes - 1));
    if (p.flag_set("compare") || trace >= 0) {
      if (p.flag_set("criteria"))
        throw options::UsageError("--compare and --criteria are separate runs: give one");
      return compare(cfg, episodes, seed, po, trace, copilot_setting(p));
    }
    const bool expert_teaches = p.get_choice("teacher", {"person", "expert"}) == "expert";
    if (expert_teaches && p.flag_set("criteria"))
      throw options::UsageError("--criteria measures the person: leave --teacher at person");
    const std::vector<Setting> settings = settings_to_run(p);
    try {
      return run_settings(p, settings, cfg, episodes, seed, po, expert_teaches);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
  });
}
