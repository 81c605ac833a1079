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

// Every group's trials under `dir` (a trial counts once it has written episodes.csv).
std::vector<Group> read_groups(const fs::path& dir) {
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
  return groups;
}

// A group's final tests and, where the study ran them, their controls with the image features
// zeroed.
struct FinalTally {
  int finals = 0, all3 = 0, finished = 0, zeroed = 0, zeroed3 = 0, labelled = 0;
  double balls = 0, zeroed_balls = 0, label_error = 0;
};

FinalTally tally_final_tests(const Group& g) {
  FinalTally f;
  for (const Table& t : g.tests) {
    const bool has_zeroed = t.has_column("features_zeroed");
    const bool has_error = t.has_column("label_error");
    bool any_final = false;
    for (std::size_t r = 0; r < t.rows(); ++r) {
      if (t.number(r, "final") != 1) continue;
      const double s = t.number(r, "score");
      if (has_zeroed && t.number(r, "features_zeroed") == 1) {
        ++f.zeroed;
        f.zeroed_balls += s;
        f.zeroed3 += s >= 3 ? 1 : 0;
        continue;
      }
      any_final = true;
      ++f.finals;
      f.balls += s;
      f.all3 += s >= 3 ? 1 : 0;
      if (has_error) {
        f.label_error += t.number(r, "label_error");
        ++f.labelled;
      }
    }
    f.finished += any_final ? 1 : 0;
  }
  return f;
}

// The final tests' table, in Markdown to `md` and as CSV to `csv`.
void write_final_tests(const std::vector<Group>& groups, std::ostream& md, std::ostream& csv) {
  csv << "group,trials,finished_trials,final_tests,final_all_three,final_mean_balls,"
         "final_label_error,zeroed_tests,zeroed_all_three,zeroed_mean_balls\n";
  md << "| condition / teacher | trials | final tests scooping 3/3 | mean balls in final tests | "
        "mean \\|a - a^e\\| in final tests | control tests (the features zeroed or from another "
        "frame, --control-features): 3/3, mean balls |\n"
     << "|---|---|---|---|---|---|\n";
  for (const auto& g : groups) {
    const FinalTally f = tally_final_tests(g);
    md << "| " << g.name << " | " << f.finished << " of " << g.episodes.size() << " | " << f.all3
       << " of " << f.finals << " | " << (f.finals ? fixed(f.balls / f.finals, 2) : "-") << " | "
       << (f.labelled ? fixed(f.label_error / f.labelled, 3) : "-") << " | "
       << (f.zeroed ? std::to_string(f.zeroed3) + " of " + std::to_string(f.zeroed) + ", " +
                          fixed(f.zeroed_balls / f.zeroed, 2)
                    : "-")
       << " |\n";
    csv << g.name << "," << g.episodes.size() << "," << f.finished << "," << f.finals << ","
        << f.all3 << "," << (f.finals ? fmt(f.balls / f.finals) : "") << ","
        << (f.labelled ? fmt(f.label_error / f.labelled) : "") << "," << f.zeroed << ","
        << f.zeroed3 << "," << (f.zeroed ? fmt(f.zeroed_balls / f.zeroed) : "") << "\n";
  }
}

struct Curve {
  std::vector<double> x, diff, teach, test_x, test;
};

// Per block of 5 teaching episodes, means over trials: the Markdown table to `md`, and the
// curves of the figure.
std::map<std::string, Curve> write_blocks(const std::vector<Group>& groups, std::ostream& md) {
  md << "\nPer block of 5 teaching episodes (mean over trials): |a - a^c|, balls scooped while "
        "teaching, and the agent's own test after the block (balls, 0-3).\n\n"
     << "| condition / teacher | block | diff | balls teaching | balls test "
        "|\n|---|---|---|---|---|\n";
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
  return curves;
}

// The figure: three panels side by side and a legend, to `path`.png and .svg.
void draw_scoop_figure(const std::map<std::string, Curve>& curves, const fs::path& path) {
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
  fig.save(path);
}

}  // namespace

void write_scoop_report(const fs::path& dir) {
  const std::vector<Group> groups = read_groups(dir);
  std::ostringstream md, csv;
  write_final_tests(groups, md, csv);
  const std::map<std::string, Curve> curves = write_blocks(groups, md);
  write_text_atomic(dir / "summary.md", md.str());
  write_text_atomic(dir / "summary.csv", csv.str());
  draw_scoop_figure(curves, dir / "scoop_study");
}

}  // namespace cubedagger::study
