// cubedagger-scoop-probe: do the image features carry the balls' positions? Runs the scripted
// expert with the onboard camera, records the encoder's 384 features, the pose and each ball's
// position in the torso (net) frame, fits ridge regressions on the first episodes and prints R^2
// on the last ones (held apart) for three inputs: the pose alone, the features alone, both; once
// over all steps and once over each ball's steps on the floor (before it is held or counted,
// while the plan still has to find it).
// Balls move with the episode seed, so what the features add beyond the pose is what they see.
// It also prints the scale of each block of the 902-D state (pose, features, reservoir): the
// spread over the recorded steps of each dimension's std and |mean|, which is what a policy
// without input normalisation sees.
//   cubedagger-scoop-probe [--episodes N] [--held-out N] [--steps N] [--camera WxH]
//                          [--balls around|in-view] [--encoder SPEC]
//   (defaults 6, 1, 600, 160x120, around, builtin)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/visual_scoop.hpp"

using namespace cubedagger;

namespace {

// Per target on the held-apart rows: R^2, the error's RMS and the target's std (metres).
struct Fit {
  Eigen::VectorXd r2, rmse, sd;
};

// Ridge regression fitted on rows [0, split), scored on rows [split, n).
Fit probe(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, Eigen::Index split, double ridge) {
  const Eigen::Index d = x.cols();
  Eigen::MatrixXd xa(x.rows(), d + 1);
  xa << x, Eigen::VectorXd::Ones(x.rows());
  const Eigen::MatrixXd xt = xa.topRows(split), yt = y.topRows(split);
  Eigen::MatrixXd a = xt.transpose() * xt;
  a.diagonal().head(d).array() += ridge * double(split);
  const Eigen::MatrixXd w = a.ldlt().solve(xt.transpose() * yt);
  const Eigen::MatrixXd xv = xa.bottomRows(x.rows() - split), yv = y.bottomRows(x.rows() - split);
  const Eigen::MatrixXd err = xv * w - yv;
  Fit f{Eigen::VectorXd(y.cols()), Eigen::VectorXd(y.cols()), Eigen::VectorXd(y.cols())};
  const double rows = double(yv.rows());
  for (Eigen::Index j = 0; j < y.cols(); ++j) {
    const double var = (yv.col(j).array() - yv.col(j).mean()).square().sum();
    f.r2[j] = 1.0 - err.col(j).squaredNorm() / std::max(var, 1e-12);
    f.rmse[j] = std::sqrt(err.col(j).squaredNorm() / rows);
    f.sd[j] = std::sqrt(var / rows);
  }
  return f;
}

// Quantile q of v (v is sorted in place).
double quantile(std::vector<double>& v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::size_t(q * double(v.size() - 1) + 0.5)];
}

void print_scale(const char* name, const Eigen::MatrixXd& x) {
  std::vector<double> sd, mean;
  for (Eigen::Index j = 0; j < x.cols(); ++j) {
    const double m = x.col(j).mean();
    mean.push_back(std::abs(m));
    sd.push_back(std::sqrt((x.col(j).array() - m).square().mean()));
  }
  std::printf("  %-10s %4d dims  std %.3g / %.3g / %.3g   |mean| %.3g / %.3g / %.3g\n", name,
              int(x.cols()), quantile(sd, 0.1), quantile(sd, 0.5), quantile(sd, 0.9),
              quantile(mean, 0.1), quantile(mean, 0.5), quantile(mean, 0.9));
}

// What the probe records at every step of the expert's episodes.
struct Recording {
  Eigen::MatrixXd pose, feat, reservoir, target;  ///< target: each ball's x, y in the net frame
  Eigen::Matrix<bool, Eigen::Dynamic, scoop::kBalls> free;  ///< the ball neither held nor counted
};

Recording record(scoop::VisualScoopEnvironment& env, int episodes, int steps) {
  scoop::ScoopExpert expert(env.robot());
  const Eigen::Index n = Eigen::Index(episodes) * steps;
  Recording r{Eigen::MatrixXd(n, 6), Eigen::MatrixXd(n, 384), Eigen::MatrixXd(n, 512),
              Eigen::MatrixXd(n, 2 * scoop::kBalls),
              Eigen::Matrix<bool, Eigen::Dynamic, scoop::kBalls>(n, scoop::kBalls)};
  VecF obs;
  Vec a(6);
  Eigen::Index row = 0;
  for (int e = 0; e < episodes; ++e) {
    env.reset(std::uint64_t(1000 + e), obs);
    expert.reset();
    for (int t = 0; t < steps; ++t, ++row) {
      const auto p = env.robot().privileged();
      r.pose.row(row) = obs.head(6).cast<double>().transpose();
      r.feat.row(row) = obs.segment(6, 384).cast<double>().transpose();
      r.reservoir.row(row) = obs.tail(512).cast<double>().transpose();
      for (int b = 0; b < scoop::kBalls; ++b) {
        const auto i = std::size_t(b);
        r.target.block(row, 2 * b, 1, 2) = p.ball_in_net_frame[i].head<2>().transpose();
        r.free(row, b) = !p.in_net[i] && !p.scooped[i];
      }
      expert.act(obs, a);
      env.step(a, obs);
    }
  }
  return r;
}

// The rows where `keep` holds, and how many of them lie before `split` (the new split).
std::vector<Eigen::Index> kept_rows(const Eigen::Matrix<bool, Eigen::Dynamic, 1>& keep,
                                    Eigen::Index split, Eigen::Index& new_split) {
  std::vector<Eigen::Index> rows;
  new_split = 0;
  for (Eigen::Index i = 0; i < keep.size(); ++i)
    if (keep[i]) {
      rows.push_back(i);
      if (i < split) ++new_split;
    }
  return rows;
}

void print_row(int ball, int coord, const Fit& pose, const Fit& feat, const Fit& both, int j) {
  std::printf(
      "  %-5s %c                                      %6.3f  %8.3f  %13.3f   %12.3f m"
      "  %17.3f m\n",
      scoop::ball_name(ball), coord ? 'y' : 'x', pose.r2[j], feat.r2[j], both.r2[j], feat.sd[j],
      feat.rmse[j]);
}

// R^2 per ball and coordinate from the pose, the features and both; with `only_free`, each
// ball's rows are those where it is still on the floor (fitted and scored there).
void print_fits(const Recording& r, Eigen::Index split, bool only_free) {
  constexpr double kRidge = 1e-3;
  Eigen::MatrixXd both(r.pose.rows(), 6 + 384);
  both << r.pose, r.feat;
  std::printf("%-42s      pose  features  pose+features   held-apart std  features' RMS error\n",
              only_free ? "R^2 while on the floor (not yet held)"
                        : "R^2 of each ball's x, y in the torso frame");
  for (int b = 0; b < scoop::kBalls; ++b) {
    Eigen::MatrixXd target = r.target.middleCols(2 * b, 2), p = r.pose, f = r.feat, pf = both;
    Eigen::Index s = split;
    if (only_free) {
      const std::vector<Eigen::Index> rows = kept_rows(r.free.col(b), split, s);
      target = Eigen::MatrixXd(target(rows, Eigen::all));
      p = r.pose(rows, Eigen::all);
      f = r.feat(rows, Eigen::all);
      pf = both(rows, Eigen::all);
      if (s < 2 || s == target.rows()) {
        std::printf("  %-5s    too few steps on the floor to fit and score\n", scoop::ball_name(b));
        continue;
      }
    }
    const Fit fp = probe(p, target, s, kRidge), ff = probe(f, target, s, kRidge),
              fb = probe(pf, target, s, kRidge);
    for (int c = 0; c < 2; ++c) print_row(b, c, fp, ff, fb, c);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int episodes = 6, held_out = 1, steps = 600, width = 160, height = 120;
  std::string balls = "around", encoder = "builtin";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--episodes" && i + 1 < argc) {
      episodes = std::atoi(argv[++i]);
    } else if (a == "--held-out" && i + 1 < argc) {
      held_out = std::atoi(argv[++i]);
    } else if (a == "--encoder" && i + 1 < argc) {
      encoder = argv[++i];
    } else if (a == "--steps" && i + 1 < argc) {
      steps = std::atoi(argv[++i]);
    } else if (a == "--balls" && i + 1 < argc) {
      balls = argv[++i];
    } else if (a == "--camera" && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%dx%d", &width, &height) != 2) width = 0;
    } else {
      width = 0;
    }
  }
  if (width < 16 || height < 16 || held_out < 1 || episodes <= held_out || steps < 1) {
    std::fprintf(stderr,
                 "usage: cubedagger-scoop-probe [--episodes N > held-out] [--held-out N>=1] "
                 "[--steps N] [--camera WxH] [--balls around|in-view] [--encoder SPEC]\n");
    return 2;
  }
  try {
    scoop::VisualScoopConfig cfg;
    cfg.robot.episode_steps = steps;
    cfg.camera_width = width;
    cfg.camera_height = height;
    cfg.pose = scoop::PoseSource::kMeasured;
    cfg.robot.balls = scoop::ball_layout_from_string(balls);
    cfg.encoder = encoder;
    scoop::VisualScoopEnvironment env(cfg);
    const Recording r = record(env, episodes, steps);
    const Eigen::Index split = r.pose.rows() - Eigen::Index(held_out) * steps;  // held apart last
    std::printf(
        "linear probe, %d episodes of %d steps (last %d held apart), camera %dx%d, balls %s, "
        "encoder %s\n",
        episodes, steps, held_out, width, height, scoop::to_string(cfg.robot.balls),
        encoder.c_str());
    print_fits(r, split, false);
    print_fits(r, split, true);
    std::printf("scale of the state's blocks over all steps (10th / 50th / 90th percentile)\n");
    print_scale("pose", r.pose);
    print_scale("features", r.feat);
    print_scale("reservoir", r.reservoir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
