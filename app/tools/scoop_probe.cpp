// cubedagger-scoop-probe: do the image features carry the balls' positions? Runs the scripted
// expert with the onboard camera, records the 384 built-in encoder features, the pose and each
// ball's position in the torso (net) frame, fits ridge regressions on the first episodes and
// prints R^2 on the last ones (held apart) for three inputs: the pose alone, the features alone,
// both.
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
    scoop::ScoopExpert expert(env.robot());
    const Eigen::Index n = Eigen::Index(episodes) * steps;
    Eigen::MatrixXd pose(n, 6), feat(n, 384), reservoir(n, 512), target(n, 2 * scoop::kBalls);
    VecF obs;
    Vec a(6);
    Eigen::Index row = 0;
    for (int e = 0; e < episodes; ++e) {
      env.reset(std::uint64_t(1000 + e), obs);
      expert.reset();
      for (int t = 0; t < steps; ++t) {
        const auto p = env.robot().privileged();
        pose.row(row) = obs.head(6).cast<double>().transpose();
        feat.row(row) = obs.segment(6, 384).cast<double>().transpose();
        reservoir.row(row) = obs.tail(512).cast<double>().transpose();
        for (int b = 0; b < scoop::kBalls; ++b)
          target.block(row, 2 * b, 1, 2) =
              p.ball_in_net_frame[std::size_t(b)].head<2>().transpose();
        ++row;
        expert.act(obs, a);
        env.step(a, obs);
      }
    }
    const Eigen::Index split = n - Eigen::Index(held_out) * steps;  // the last ones held apart
    Eigen::MatrixXd both(n, 6 + 384);
    both << pose, feat;
    const double ridge = 1e-3;
    const Fit r_pose = probe(pose, target, split, ridge);
    const Fit r_feat = probe(feat, target, split, ridge);
    const Fit r_both = probe(both, target, split, ridge);
    std::printf(
        "linear probe, %d episodes of %d steps (last %d held apart), camera %dx%d, balls %s, "
        "encoder %s\n",
        episodes, steps, held_out, width, height, scoop::to_string(cfg.robot.balls),
        encoder.c_str());
    std::printf(
        "R^2 of each ball's x, y in the torso frame      pose  features  pose+features"
        "   held-apart std  features' RMS error\n");
    for (int b = 0; b < scoop::kBalls; ++b)
      for (int c = 0; c < 2; ++c) {
        const int j = 2 * b + c;
        std::printf(
            "  %-5s %c                                      %6.3f  %8.3f  %13.3f   %12.3f m"
            "  %17.3f m\n",
            scoop::ball_name(b), c ? 'y' : 'x', r_pose.r2[j], r_feat.r2[j], r_both.r2[j],
            r_feat.sd[j], r_feat.rmse[j]);
      }
    std::printf("scale of the state's blocks over all steps (10th / 50th / 90th percentile)\n");
    print_scale("pose", pose);
    print_scale("features", feat);
    print_scale("reservoir", reservoir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
