#include "cubedagger/study/report.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "cubedagger/study/claims.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study {

namespace fs = std::filesystem;
using plot::Axes;
using plot::Color;
using plot::Figure;
using plot::HAlign;
using plot::hex;
using plot::Point;
using plot::Stroke;
using plot::VAlign;

namespace {

const Color kInk = hex(0x222222);
const Color kExpert = hex(0x333333);

constexpr double kPanelW = 430, kPanelH = 220;
constexpr double kLeft = 86, kColGap = 100, kRowGap = 78, kTop = 96, kBottom = 58, kRight = 40;

struct Curve {
  std::vector<double> x, mean, lo, hi;
};

Curve mean_curve(const StudyData& data, const std::string& task, const std::string& method,
                 bool diff) {
  std::vector<std::vector<double>> per_episode;
  for (const auto& r : data.runs) {
    if (r.task != task || r.method != method) continue;
    const auto& v = diff ? r.diff : r.score;
    if (per_episode.size() < v.size()) per_episode.resize(v.size());
    for (std::size_t e = 0; e < v.size(); ++e) per_episode[e].push_back(v[e]);
  }
  Curve c;
  for (std::size_t e = 0; e < per_episode.size(); ++e) {
    const Stat s = stat_of(per_episode[e]);
    if (s.n == 0) continue;
    c.x.push_back(static_cast<double>(e + 1));
    c.mean.push_back(s.mean);
    // One standard deviation, clipped to the seeds' own range (Diff never shows below 0).
    c.lo.push_back(std::max(s.mean - s.std, s.min));
    c.hi.push_back(std::min(s.mean + s.std, s.max));
  }
  return c;
}

void legend(Figure& fig, const std::vector<std::string>& methods, double y,
            const std::string& extra_label, bool extra_dashed,
            const std::string& solid_label = "") {
  // Centre the legend row over the figure.
  std::vector<double> widths;
  double total = 0;
  for (const auto& m : methods) {
    widths.push_back(30 + fig.text_width(m, 13, true) + 22);
    total += widths.back();
  }
  const double extra_w = extra_label.empty() ? 0 : 34 + fig.text_width(extra_label, 13);
  const double solid_w = solid_label.empty() ? 0 : 54 + fig.text_width(solid_label, 13);
  total += extra_w + solid_w;
  double x = (fig.width() - total) / 2;
  for (std::size_t i = 0; i < methods.size(); ++i) {
    const Color c = plot::condition_color(methods[i], static_cast<int>(i));
    fig.line(x, y, x + 24, y, {c, 3.0});
    fig.text(x + 30, y, methods[i], 13, kInk, HAlign::kLeft, VAlign::kMiddle, false, true);
    x += widths[i];
  }
  if (!extra_label.empty()) {
    fig.line(x, y, x + 26, y, {kExpert, 1.8, extra_dashed});
    fig.text(x + 32, y, extra_label, 13, kInk, HAlign::kLeft, VAlign::kMiddle);
    x += extra_w + 20;
  }
  if (!solid_label.empty()) {
    fig.line(x, y, x + 26, y, {hex(0xaaaaaa), 1.4});
    fig.text(x + 32, y, solid_label, 13, kInk, HAlign::kLeft, VAlign::kMiddle);
  }
}

void range_of(const std::vector<double>& v, double& lo, double& hi) {
  for (double x : v) {
    if (!std::isfinite(x)) continue;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
}

}  // namespace

Figure learning_figure(const StudyData& data) {
  const int rows = static_cast<int>(data.tasks.size());
  const int width = static_cast<int>(kLeft + 2 * kPanelW + kColGap + kRight);
  const int height = static_cast<int>(kTop + rows * kPanelH + (rows - 1) * kRowGap + kBottom);
  Figure fig(width, height);
  fig.text(width / 2.0, 30, "Data collection: Diff = mean |a - a^c| and Score = sum of rewards", 17,
           kInk, HAlign::kCenter, VAlign::kMiddle, false, true);
  legend(fig, data.methods, 62, "expert (average)", true);

  for (int r = 0; r < rows; ++r) {
    const std::string& task = data.tasks[static_cast<std::size_t>(r)];
    const double top = kTop + r * (kPanelH + kRowGap);
    for (int col = 0; col < 2; ++col) {
      const bool diff = col == 0;
      const double left = kLeft + col * (kPanelW + kColGap);
      Axes ax(left, top + 20, kPanelW, kPanelH - 20);
      std::map<std::string, Curve> curves;
      double xmax = 1, lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const auto& m : data.methods) {
        Curve c = mean_curve(data, task, m, diff);
        if (!c.x.empty()) xmax = std::max(xmax, c.x.back());
        range_of(c.lo, lo, hi);
        range_of(c.hi, lo, hi);
        curves[m] = std::move(c);
      }
      auto b = data.baselines.find(task);
      const bool expert_line = !diff && b != data.baselines.end() && b->second.present;
      if (expert_line) range_of({b->second.expert_clean_mean}, lo, hi);
      if (diff) lo = std::min(lo, 0.0);
      if (!std::isfinite(lo)) lo = 0, hi = 1;
      ax.set_x_range(1, std::max(2.0, xmax));
      ax.set_y_range(lo, hi);
      ax.nice_y(5);
      ax.draw(fig, task + (diff ? ": Diff" : ": Score"), "episode",
              diff ? "Diff = mean |a - a^c|" : "Score (sum of rewards)");
      int idx = 0;
      for (const auto& m : data.methods) {
        const Curve& c = curves[m];
        const Color col = plot::condition_color(m, idx++);
        if (c.x.empty()) continue;
        std::vector<Point> band = ax.map(c.x, c.hi);
        std::vector<Point> lower = ax.map(c.x, c.lo);
        band.insert(band.end(), lower.rbegin(), lower.rend());
        fig.fill_polygon(band, col, 0.14);
      }
      idx = 0;
      for (const auto& m : data.methods) {
        const Curve& c = curves[m];
        const Color col = plot::condition_color(m, idx++);
        if (c.x.size() == 1) {
          const auto p = ax.map(c.x, c.mean);
          if (!p.empty()) fig.circle(p[0].x, p[0].y, 3.5, col, 1.0);
        }
        fig.polyline(ax.map(c.x, c.mean), {col, 2.2});
      }
      if (expert_line) {
        const double y = ax.py(b->second.expert_clean_mean);
        fig.line(ax.left(), y, ax.left() + ax.width(), y, {kExpert, 1.8, true});
      }
    }
  }
  return fig;
}

Figure evaluation_figure(const StudyData& data) {
  std::vector<std::string> rows_tasks = data.tasks;
  if (data.tasks.size() > 1) rows_tasks.push_back("all");
  const int rows = static_cast<int>(rows_tasks.size());
  const int width = static_cast<int>(kLeft + 2 * kPanelW + kColGap + kRight);
  const int height = static_cast<int>(kTop + rows * kPanelH + (rows - 1) * kRowGap + kBottom);
  Figure fig(width, height);
  fig.text(width / 2.0, 30, "Retention and Robustness, normalised (0 = zero action, 1 = expert)",
           17, kInk, HAlign::kCenter, VAlign::kMiddle, false, true);
  legend(fig, {}, 62, "expert's worst case (normalised)", true, "expert's average (= 1)");
  const int m_count = static_cast<int>(data.methods.size());

  for (int r = 0; r < rows; ++r) {
    const std::string& task = rows_tasks[static_cast<std::size_t>(r)];
    const double top = kTop + r * (kPanelH + kRowGap);
    for (int col = 0; col < 2; ++col) {
      const bool retention = col == 0;
      const double left = kLeft + col * (kPanelW + kColGap);
      Axes ax(left, top + 20, kPanelW, kPanelH - 20);
      // Values per condition.
      std::vector<std::vector<double>> values(static_cast<std::size_t>(m_count));
      double lo = 0, hi = 1;
      for (int i = 0; i < m_count; ++i) {
        for (const auto& run : data.runs) {
          if (run.method != data.methods[static_cast<std::size_t>(i)]) continue;
          if (task != "all" && run.task != task) continue;
          values[static_cast<std::size_t>(i)].push_back(retention ? run.retention : run.robustness);
        }
        range_of(values[static_cast<std::size_t>(i)], lo, hi);
        const Stat st = stat_of(values[static_cast<std::size_t>(i)]);
        if (st.n > 0) range_of({st.mean - st.std, st.mean + st.std}, lo, hi);
      }
      // The expert's worst case, normalised (the minimum over tasks for the pooled row).
      double worst = std::numeric_limits<double>::quiet_NaN();
      for (const auto& [t, b] : data.baselines) {
        if (!b.present || (task != "all" && t != task)) continue;
        if (task == "all" && std::find(data.tasks.begin(), data.tasks.end(), t) == data.tasks.end())
          continue;
        const double w =
            retention
                ? normalise(b.expert_clean_min, b.zero_clean_mean, b.expert_clean_mean)
                : normalise(b.expert_disturbed_min, b.zero_disturbed_mean, b.expert_disturbed_mean);
        worst = std::isnan(worst) ? w : std::min(worst, w);
      }
      if (std::isfinite(worst)) range_of({worst}, lo, hi);
      ax.set_x_range(-0.6, m_count - 0.4);
      ax.set_y_range(lo, hi);
      ax.nice_y(5);
      const std::string name = task == "all" ? "all tasks" : task;
      ax.draw(fig, name + (retention ? ": Retention" : ": Robustness"), "",
              retention ? "Retention (mean score in collection)" : "Robustness (disturbed score)",
              data.methods);
      // Expert level (1) as a thin solid line, worst case dashed.
      fig.line(ax.left(), ax.py(1.0), ax.left() + ax.width(), ax.py(1.0), {hex(0xaaaaaa), 1.0});
      if (std::isfinite(worst)) {
        const double y = ax.py(worst);
        fig.line(ax.left(), y, ax.left() + ax.width(), y, {kExpert, 1.8, true});
      }
      for (int i = 0; i < m_count; ++i) {
        const auto& v = values[static_cast<std::size_t>(i)];
        const Stat s = stat_of(v);
        if (s.n == 0) continue;
        const Color c = plot::condition_color(data.methods[static_cast<std::size_t>(i)], i);
        const double x = ax.px(i);
        const double half = 0.3 * ax.width() / (m_count + 0.2);
        // Bar from 0 to the mean, error bar of one standard deviation, a dot per run.
        const double y0 = ax.py(0.0);  // the y range always contains 0
        const double ym = ax.py(s.mean);
        fig.fill_rect(x - half, std::min(y0, ym), 2 * half, std::abs(y0 - ym), c, 0.28);
        fig.line(x - half, ym, x + half, ym, {c, 2.6});
        const double ylo = ax.py(s.mean - s.std), yhi = ax.py(s.mean + s.std);
        fig.line(x, ylo, x, yhi, {kInk, 1.4});
        fig.line(x - half * 0.35, ylo, x + half * 0.35, ylo, {kInk, 1.4});
        fig.line(x - half * 0.35, yhi, x + half * 0.35, yhi, {kInk, 1.4});
        for (std::size_t k = 0; k < v.size(); ++k) {
          if (!std::isfinite(v[k])) continue;
          // Deterministic jitter so that equal values stay visible.
          const double jitter = ((static_cast<double>((k * 7919) % 97) / 96.0) - 0.5) * half * 1.2;
          fig.circle(x + jitter, ax.py(v[k]), 2.6, c, 0.85);
        }
      }
    }
  }
  return fig;
}

std::vector<fs::path> write_report(const StudyData& data, const fs::path& study_dir,
                                   const fs::path& figures_dir) {
  std::vector<fs::path> written;
  fs::create_directories(figures_dir);
  const Figure learning = learning_figure(data);
  learning.save(figures_dir / "learning");
  written.push_back(figures_dir / "learning.png");
  written.push_back(figures_dir / "learning.svg");
  const Figure evaluation = evaluation_figure(data);
  evaluation.save(figures_dir / "evaluation");
  written.push_back(figures_dir / "evaluation.png");
  written.push_back(figures_dir / "evaluation.svg");
  write_text_atomic(study_dir / "summary.csv", summary_table(data).to_csv());
  write_text_atomic(study_dir / "runs.csv", runs_table(data).to_csv());
  write_text_atomic(study_dir / "summary.md", summary_markdown(data));
  written.push_back(study_dir / "summary.csv");
  written.push_back(study_dir / "runs.csv");
  written.push_back(study_dir / "summary.md");
  const auto claims = evaluate_claims(data);
  write_text_atomic(study_dir / "claims.csv", claims_table(claims).to_csv());
  write_text_atomic(study_dir / "claims.md", claims_markdown(claims));
  written.push_back(study_dir / "claims.csv");
  written.push_back(study_dir / "claims.md");
  const auto causes = explain_claims(data, claims);
  write_text_atomic(study_dir / "claims-causes.csv", causes_table(causes).to_csv());
  write_text_atomic(study_dir / "claims-causes.md", causes_markdown(causes));
  written.push_back(study_dir / "claims-causes.csv");
  written.push_back(study_dir / "claims-causes.md");
  return written;
}

}  // namespace cubedagger::study
