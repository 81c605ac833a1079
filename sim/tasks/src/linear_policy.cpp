#include "cubedagger/sim/linear_policy.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace cubedagger::sim {

void LinearPolicy::act(const VecF& observation, Vec& action) const {
  const Vec s = (observation.cast<double>() - mean).cwiseQuotient(stddev);
  action = (weights * s + bias).cwiseMax(-1.0).cwiseMin(1.0);
}

namespace {

[[noreturn]] void bad(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error("expert weight file '" + path + "', line " + std::to_string(line) +
                           ": " + what +
                           ". Fix: restore the file from resources/experts/ or retrain it "
                           "(docs/tasks.md gives the command).");
}

Vec read_row(std::istream& in, const std::string& path, int& line, const std::string& key, int n) {
  std::string text;
  ++line;
  if (!std::getline(in, text)) bad(path, line, "unexpected end of file, expected '" + key + "'");
  std::istringstream row(text);
  std::string k;
  row >> k;
  if (k != key) bad(path, line, "expected '" + key + "', found '" + k + "'");
  Vec v(n);
  for (int i = 0; i < n; ++i) {
    if (!(row >> v[i]) || !std::isfinite(v[i])) {
      bad(path, line, "expected " + std::to_string(n) + " finite numbers after '" + key + "'");
    }
  }
  double extra;
  if (row >> extra) bad(path, line, "more than " + std::to_string(n) + " numbers");
  return v;
}

int read_count(std::istream& in, const std::string& path, int& line, const std::string& key) {
  std::string text, k;
  ++line;
  if (!std::getline(in, text)) bad(path, line, "unexpected end of file, expected '" + key + "'");
  std::istringstream row(text);
  int n = 0;
  if (!(row >> k >> n) || k != key || n <= 0 || n > 100000) {
    bad(path, line, "expected '" + key + " <positive count>'");
  }
  return n;
}

}  // namespace

LinearPolicy LinearPolicy::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error("expert weight file '" + path +
                             "' cannot be opened. Fix: set CUBEDAGGER_RESOURCE_DIR to the folder "
                             "holding experts/, or retrain it (docs/tasks.md).");
  }
  int line = 1;
  std::string header;
  std::getline(in, header);
  if (header != "cubedagger-linear-policy 1") {
    bad(path, line, "not a linear policy file (header '" + header + "')");
  }
  LinearPolicy p;
  const int ns = read_count(in, path, line, "obs_dim");
  const int na = read_count(in, path, line, "action_dim");
  p.mean = read_row(in, path, line, "mean", ns);
  p.stddev = read_row(in, path, line, "std", ns);
  if (p.stddev.minCoeff() <= 0.0) bad(path, line, "std entries must be positive");
  p.weights.resize(na, ns);
  for (int r = 0; r < na; ++r) p.weights.row(r) = read_row(in, path, line, "w", ns).transpose();
  p.bias = read_row(in, path, line, "bias", na);
  return p;
}

void LinearPolicy::save(const std::string& path) const {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write expert weight file '" + path + "'");
  out << "cubedagger-linear-policy 1\nobs_dim " << mean.size() << "\naction_dim " << bias.size()
      << "\n"
      << std::setprecision(9);
  auto row = [&](const char* key, const auto& v) {
    out << key;
    for (Eigen::Index i = 0; i < v.size(); ++i) out << ' ' << v[i];
    out << '\n';
  };
  row("mean", mean);
  row("std", stddev);
  for (Eigen::Index r = 0; r < weights.rows(); ++r) row("w", Vec(weights.row(r).transpose()));
  row("bias", bias);
  if (!out) throw std::runtime_error("failed writing expert weight file '" + path + "'");
}

void LinearExpert::act(const VecF& observation, Vec& action) {
  if (observation.size() != policy_.observation_dim()) {
    throw std::invalid_argument(
        "expert '" + name_ + "': observation has " + std::to_string(observation.size()) +
        " entries, its weights expect " + std::to_string(policy_.observation_dim()));
  }
  policy_.act(observation, action);
}

}  // namespace cubedagger::sim
