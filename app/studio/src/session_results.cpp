#include "session_results.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <QStringList>

#include "cubedagger/record/json.hpp"

namespace cubedagger::studio {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// An ended episode's result from its row alone: its kind, score and steps.
session::EpisodeSummary from_row(const record::SessionStore& store,
                                 const record::EpisodeInfo& info) {
  session::EpisodeSummary s;
  s.episode = info.episode;
  s.evaluation = info.mode == "deploy";
  s.score = info.score;
  s.steps = store.step_count(info.episode);
  s.expert_share = kNaN;
  s.diff = kNaN;
  s.stopped = info.outcome == "stopped";
  s.terminated = info.outcome == "failure" || info.outcome == "success";
  return s;
}

bool ended_normally(const record::EpisodeInfo& info) {
  return info.ended && info.outcome != "aborted" && info.outcome != "interrupted";
}

}  // namespace

std::string episode_result_json(const session::EpisodeSummary& r) {
  const record::Json j = {{"evaluation", r.evaluation},
                          {"steps", r.steps},
                          {"score", record::json_value(r.score)},
                          {"expert_share", record::json_value(r.expert_share)},
                          {"diff", record::json_value(r.diff)},
                          {"stopped", r.stopped},
                          {"terminated", r.terminated}};
  return record::json_dump(j);
}

session::EpisodeSummary parse_episode_result(const std::string& value, const std::string& key) {
  const record::Json j = record::json_parse(value, "the meta value '" + key + "'");
  record::json_object(j, key);
  const auto member = [&](const char* name) -> const record::Json& {
    const record::Json& m = record::json_member(j, name);
    if (m.is_null()) throw std::runtime_error(key + ": the member '" + name + "' is missing");
    return m;
  };
  session::EpisodeSummary s;
  s.evaluation = record::json_bool(member("evaluation"), key + ".evaluation");
  s.steps = record::json_int(member("steps"), key + ".steps");
  s.score = record::json_number(member("score"), key + ".score");
  s.expert_share = record::json_number(member("expert_share"), key + ".expert_share");
  s.diff = record::json_number(member("diff"), key + ".diff");
  s.stopped = record::json_bool(member("stopped"), key + ".stopped");
  s.terminated = record::json_bool(member("terminated"), key + ".terminated");
  if (s.steps < 0) throw std::runtime_error(key + ".steps: negative (" + value + ")");
  if (!std::isfinite(s.score)) throw std::runtime_error(key + ".score: not a finite number");
  // A mean of weights in [0, 1], up to its rounding.
  if (!(s.expert_share >= -1e-9 && s.expert_share <= 1 + 1e-9) && !std::isnan(s.expert_share))
    throw std::runtime_error(key + ".expert_share: outside [0, 1]");
  return s;
}

StoredResults read_stored_results(const record::SessionStore& store) {
  StoredResults out;
  for (const record::EpisodeInfo& info : store.episodes()) {
    const std::string key = episode_result_key(info.episode);
    const std::string value = store.meta(key);
    if (value.empty()) {
      if (!ended_normally(info)) continue;  // no result: the episode never ended
      out.episodes.push_back(from_row(store, info));
      ++out.from_rows;
      continue;
    }
    try {
      session::EpisodeSummary s = parse_episode_result(value, key);
      s.episode = info.episode;
      out.episodes.push_back(s);
    } catch (const std::exception& e) {
      out.problems.push_back(e.what());
      out.episodes.push_back(from_row(store, info));
      ++out.from_rows;
    }
  }
  return out;
}

StoredResults read_stored_results(const std::string& path) {
  record::SessionStore store(path, record::OpenMode::kReadOnly);
  return read_stored_results(store);
}

ui::EarlierResults earlier_results_of(const std::string& path) {
  ui::EarlierResults out;
  const QString file = QString::fromStdString(path);
  StoredResults stored;
  try {
    stored = read_stored_results(path);
  } catch (const std::exception& e) {
    out.problem = QStringLiteral(
                      "The results of '%1' could not be read (%2): the panel shows "
                      "this run's results only.")
                      .arg(file, QString::fromStdString(e.what()));
    return out;
  }
  out.episodes = std::move(stored.episodes);
  if (stored.from_rows > 0)
    out.note = QStringLiteral(
                   "%1 of the %2 earlier episodes show their score from the session "
                   "file's episode table, without the expert's share (recorded before "
                   "results were stored, or unreadable).")
                   .arg(stored.from_rows)
                   .arg(out.episodes.size());
  if (!stored.problems.empty()) {
    QStringList lines;
    for (const auto& p : stored.problems) lines << QString::fromStdString(p);
    out.problem = QStringLiteral(
                      "%1 stored result(s) in '%2' are malformed: %3. Those episodes "
                      "show their score from the file's episode table, without the "
                      "expert's share; the session opens regardless.")
                      .arg(stored.problems.size())
                      .arg(file, lines.join(QStringLiteral("; ")));
  }
  return out;
}

}  // namespace cubedagger::studio
