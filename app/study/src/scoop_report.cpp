// The scoop study's report: per block of teaching episodes the mean |a - a^c|, the balls scooped
// while teaching and the agent's own test scores; the count of final tests that scoop all three.
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "cubedagger/study/plot.hpp"
#include "cubedagger/study/scoop_study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study {

namespace fs = std::filesystem;

namespace {

struct Group {
  std::string name;  // condition_teacher
  std::vector<Table> episodes, tests;
};

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

void write_scoop_report(const fs::path& dir) {
  std::vector<Group> groups;
  std::vector<fs::path> subdirs;
  for (const auto& d : fs::directory_iterator(dir))
    if (d.is_directory()) subdirs.push_back(d.path());
  std::sort(subdirs.begin(), subdirs.end());
  for (const auto& sd : subdirs) {
    Group g;
    g.name = sd.filename().string();
    std::vector<fs::path> trials;
    for (const auto& t : fs::directory_iterator(sd))
      if (t.is_directory() && fs::exists(t.path() / "episodes.csv")) trials.push_back(t.path());
    std::sort(trials.begin(), trials.end());
    for (const auto& t : trials) {
      g.episodes.push_back(Table::read(t / "episodes.csv", {"episode", "score", "diff"}));
      g.tests.push_back(Table::read(t / "tests.csv", {"after_episode", "final", "score"}));
    }
    if (!g.episodes.empty()) groups.push_back(std::move(g));
  }

  std::ostringstream md, csv;
  csv << "group,trials,finished_trials,final_tests,final_all_three,final_mean_balls,"
         "final_label_error,zeroed_tests,zeroed_all_three,zeroed_mean_balls\n";
  md << "| condition / teacher | trials | final tests scooping 3/3 | mean balls in final tests | "
        "mean \\|a - a^e\\| in final tests | with the features zeroed: 3/3, mean balls |\n"
     << "|---|---|---|---|---|---|\n";
  for (const auto& g : groups) {
    // Final tests and, where the study ran them, their controls with the image features zeroed.
    int finals = 0, all3 = 0, finished = 0, zeroed = 0, zeroed3 = 0, labelled = 0;
    double balls = 0, zeroed_balls = 0, label_error = 0;
    for (std::size_t k = 0; k < g.tests.size(); ++k) {
      const Table& t = g.tests[k];
      const bool has_zeroed = t.has_column("features_zeroed");
      const bool has_error = t.has_column("label_error");
      bool any_final = false;
      for (std::size_t r = 0; r < t.rows(); ++r) {
        if (t.number(r, "final") != 1) continue;
        const double s = t.number(r, "score");
        if (has_zeroed && t.number(r, "features_zeroed") == 1) {
          ++zeroed;
          zeroed_balls += s;
          zeroed3 += s >= 3 ? 1 : 0;
          continue;
        }
        any_final = true;
        ++finals;
        balls += s;
        all3 += s >= 3 ? 1 : 0;
        if (has_error) {
          label_error += t.number(r, "label_error");
          ++labelled;
        }
      }
      finished += any_final ? 1 : 0;
    }
    md << "| " << g.name << " | " << finished << " of " << g.episodes.size() << " | " << all3
       << " of " << finals << " | " << (finals ? fixed(balls / finals, 2) : "-") << " | "
       << (labelled ? fixed(label_error / labelled, 3) : "-") << " | "
       << (zeroed ? std::to_string(zeroed3) + " of " + std::to_string(zeroed) + ", " +
                        fixed(zeroed_balls / zeroed, 2)
                  : "-")
       << " |\n";
    csv << g.name << "," << g.episodes.size() << "," << finished << "," << finals << "," << all3
        << "," << (finals ? fmt(balls / finals) : "") << ","
        << (labelled ? fmt(label_error / labelled) : "") << "," << zeroed << "," << zeroed3 << ","
        << (zeroed ? fmt(zeroed_balls / zeroed) : "") << "\n";
  }

  // Per block of 5 teaching episodes, means over trials.
  md << "\nPer block of 5 teaching episodes (mean over trials): |a - a^c|, balls scooped while "
        "teaching, and the agent's own test after the block (balls, 0-3).\n\n"
     << "| condition / teacher | block | diff | balls teaching | balls test "
        "|\n|---|---|---|---|---|\n";
  struct Curve {
    std::vector<double> x, diff, teach, test_x, test;
  };
  std::map<std::string, Curve> curves;
  for (const auto& g : groups) {
    int max_ep = 0;
    for (const auto& t : g.episodes)
      for (std::size_t r = 0; r < t.rows(); ++r)
        max_ep = std::max(max_ep, int(t.number(r, "episode")));
    Curve& c = curves[g.name];
    for (int b0 = 1; b0 <= max_ep; b0 += 5) {
      double d = 0, s = 0;
      int n = 0;
      for (const auto& t : g.episodes)
        for (std::size_t r = 0; r < t.rows(); ++r) {
          const int e = int(t.number(r, "episode"));
          if (e < b0 || e >= b0 + 5) continue;
          d += t.number(r, "diff");
          s += t.number(r, "score");
          ++n;
        }
      double ts = 0;
      int tn = 0;
      for (const auto& t : g.tests)
        for (std::size_t r = 0; r < t.rows(); ++r)
          if (t.number(r, "final") == 0 && int(t.number(r, "after_episode")) == b0 + 4) {
            ts += t.number(r, "score");
            ++tn;
          }
      if (n == 0) continue;
      md << "| " << g.name << " | " << b0 << "-" << b0 + 4 << " | " << fixed(d / n, 3) << " | "
         << fixed(s / n, 2) << " | " << (tn ? fixed(ts / tn, 2) : "-") << " |\n";
      c.x.push_back(b0 + 2);
      c.diff.push_back(d / n);
      c.teach.push_back(s / n);
      if (tn) {
        c.test_x.push_back(b0 + 4);
        c.test.push_back(ts / tn);
      }
    }
  }
  write_text_atomic(dir / "summary.md", md.str());
  write_text_atomic(dir / "summary.csv", csv.str());

  // Figure: three panels side by side.
  plot::Figure fig(1500, 470);
  fig.fill_rect(0, 0, 1500, 470, plot::hex(0xffffff), 1.0);
  const char* titles[3] = {"mean |a - a^c| while teaching", "balls scooped while teaching",
                           "agent alone: balls in its test"};
  const char* ylabels[3] = {"|a - a^c|", "balls", "balls"};
  double max_diff = 0.05;
  for (const auto& [name, c] : curves)
    for (double v : c.diff) max_diff = std::max(max_diff, v);
  for (int p = 0; p < 3; ++p) {
    plot::Axes ax(70 + p * 480, 40, 400, 340);
    ax.set_x_range(0, 30);
    ax.set_y_range(0, p == 0 ? max_diff * 1.1 : 3.2);
    ax.nice_y();
    ax.draw(fig, titles[p], "teaching episode", ylabels[p]);
    int idx = 0;
    for (const auto& [name, c] : curves) {
      const std::string method = name.substr(0, name.find('_'));
      plot::Stroke st{plot::condition_color(method, idx), 2.0,
                      name.find("_human") != std::string::npos, 1.0};
      const auto& xs = p == 2 ? c.test_x : c.x;
      const auto& ys = p == 0 ? c.diff : p == 1 ? c.teach : c.test;
      if (!xs.empty()) fig.polyline(ax.map(xs, ys), st);
      for (std::size_t i = 0; i < xs.size(); ++i) {
        const auto pt = ax.map({xs[i]}, {ys[i]});
        fig.circle(pt[0].x, pt[0].y, 3.5, st.color, 1.0);
      }
      ++idx;
    }
  }
  int idx = 0;
  double lx = 70;
  for (const auto& [name, c] : curves) {
    const std::string method = name.substr(0, name.find('_'));
    const plot::Color col = plot::condition_color(method, idx);
    fig.line(lx, 440, lx + 30, 440, {col, 3.0, name.find("_human") != std::string::npos, 1.0});
    fig.text(lx + 36, 445, name, 14, plot::hex(0x222222));
    lx += 60 + fig.text_width(name, 14);
    ++idx;
  }
  fig.save(dir / "scoop_study");
}

}  // namespace cubedagger::study
