#include "unattended_run.hpp"

#include <time.h>

#include <QCoreApplication>
#include <QDir>
#include <QElapsedTimer>
#include <QEventLoop>
#include <QThread>
#include <QTimer>
#include <algorithm>
#include <cstdio>
#include <string>

#include "cubedagger/ui/weight_bars.hpp"

namespace cubedagger::studio {

double unattended_timeout_s(const StudioOptions& o, int episode_steps) {
  if (o.timeout_s > 0) return o.timeout_s;
  if (o.measure_s > 0) return std::max(1800.0, o.measure_s + 600.0);
  // Every teaching episode and evaluation at the real-time 30 Hz, four times over: a lockstep
  // session on a loaded machine runs slower than real time, a hung one still ends.
  const int evaluations = o.evaluate_every > 0 ? o.episodes / o.evaluate_every : 0;
  const double session_s = double(o.episodes + evaluations) * episode_steps / 30.0;
  return std::max(1800.0, 4.0 * session_s);
}

namespace {

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Why the session waits for an operator (empty when it does not): a latched protective stop or a
// paused episode (a teacher lost or failed, or paused by the operator).
std::string operator_needed(const session::Snapshot& s) {
  if (s.protective_stop) return "the protective stop is latched";
  if (s.phase == session::Phase::kPaused)
    return s.pause_reason.empty() ? std::string("the episode is paused") : s.pause_reason;
  return {};
}

// The command line wins over the saved settings; an unattended run is taught by the simulated
// expert unless asked otherwise. A lockstep session is a scoop-study trial: it starts from the
// defaults, never from what the session dialog saved last, so that one command line always runs
// the same session.
ui::SessionSettings unattended_settings(const ui::MainWindow& window, const StudioOptions& o) {
  ui::SessionSettings base = window.settings();
  if (o.session.lockstep) {
    base = ui::SessionSettings{};
    base.apply_task_defaults();
    base.apply_method_defaults();
  }
  ui::SessionSettings s = with_command_line(base, o);
  if (!o.overridden.contains("teacher")) s.teacher = QStringLiteral("expert");
  s.auto_episodes = o.measure_s > 0 ? 1000000 : o.episodes;
  s.auto_evaluate_every = o.evaluate_every;
  s.lockstep = o.session.lockstep;
  return s;
}

void print_session_line(const ui::SessionSettings& s, const StudioOptions& o, int episode_steps) {
  const QString steps = QStringLiteral("%1 steps per episode").arg(episode_steps);
  const QString length =
      o.measure_s > 0
          ? QStringLiteral("measuring for %1 s").arg(o.measure_s)
          : QStringLiteral("%1 episodes%2").arg(o.episodes).arg(s.lockstep ? ", lockstep" : "");
  std::printf("CubeDAgger Studio unattended session: task %s, method %s, teacher %s, %s, %s, %s\n",
              qPrintable(s.task), qPrintable(s.method), qPrintable(s.teacher),
              qPrintable(s.learning_summary()), qPrintable(steps), qPrintable(length));
  std::fflush(stdout);
}

// A device teacher connects on a thread of its own: the first episode starts once it is ready
// (or after --pause-wait, when the episode then pauses and the session ends), so that a device
// still connecting is not taken for a lost teacher.
void wait_for_teacher(session::TeachingLoop& loop, double wait_s) {
  QElapsedTimer connecting;
  connecting.start();
  while (double(connecting.elapsed()) * 1e-3 < wait_s) {
    const auto snap = loop.snapshot();
    if (snap && snap->teacher_status.ok()) break;
    QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    QThread::msleep(10);
  }
}

// What ends an unattended session while it runs, checked every poll: its end, a pause nobody
// will resume (said at once; the session ends --pause-wait seconds later, what was recorded
// kept), a failed recording, a fault, the timeout.
class UnattendedWatch {
 public:
  UnattendedWatch(const StudioOptions& o, double timeout_s) : o_(o), timeout_s_(timeout_s) {}

  /// -1: go on; otherwise the exit code (0 the session ended as planned).
  int check(const session::Snapshot* snap, double t) {
    if (o_.measure_s > 0 ? t >= o_.measure_s : snap && snap->phase == session::Phase::kFinished)
      return 0;
    if (pause_ended(snap, t)) return 1;
    if (snap && snap->recording_status.health == devices::Health::kFailed)
      return fail(snap->recording_status.message);
    if (snap && snap->phase == session::Phase::kFault)
      return fail(snap->environment_status.message);
    if (t > timeout_s_) {
      std::fprintf(stderr,
                   "cubedagger-studio: the session did not finish within %.0f s; what it "
                   "recorded is kept (give a longer --timeout SECONDS)\n",
                   timeout_s_);
      return 1;
    }
    return -1;
  }

 private:
  static int fail(const std::string& why) {
    std::fprintf(stderr, "cubedagger-studio: %s\n", why.c_str());
    return 1;
  }

  bool pause_ended(const session::Snapshot* snap, double t) {
    const std::string why = snap ? operator_needed(*snap) : std::string();
    if (why != waiting_for_ && !why.empty()) {
      if (waiting_for_.empty()) waiting_since_ = t;
      std::fprintf(stderr,
                   "cubedagger-studio: the session waits for an operator: %s; unattended, it ends "
                   "%.0f s after the pause began (--pause-wait)\n",
                   why.c_str(), o_.pause_wait_s);
      std::fflush(stderr);
    }
    waiting_for_ = why;
    if (why.empty() || t - waiting_since_ < o_.pause_wait_s) return false;
    std::fprintf(stderr,
                 "cubedagger-studio: nobody resumed the session within %.0f s (%s): it ends "
                 "here, with what was recorded so far kept\n",
                 o_.pause_wait_s, why.c_str());
    return true;
  }

  const StudioOptions& o_;
  double timeout_s_;
  std::string waiting_for_;
  double waiting_since_ = 0;
};

// Screenshots every --screenshot-every seconds, numbered in order.
class Screenshots {
 public:
  explicit Screenshots(const StudioOptions& o) : o_(o) {}
  void maybe_take(ui::MainWindow& window, double t) {
    if (o_.screenshot_dir.isEmpty() || t < next_) return;
    take(window);
    next_ += o_.screenshot_every_s;
  }
  void take(ui::MainWindow& window) {
    const QString path =
        QDir(o_.screenshot_dir)
            .filePath(QStringLiteral("studio_%1.png").arg(count_++, 3, 10, QChar('0')));
    if (!window.grab().save(path))
      std::fprintf(stderr, "cubedagger-studio: cannot write %s\n", qPrintable(path));
  }
  int count() const { return count_; }

 private:
  const StudioOptions& o_;
  int count_ = 0;
  double next_ = 1.0;
};

// What the GUI, the process and the 3-D view cost over the session.
struct Costs {
  double wall_s = 0, gui_cpu_s = 0, process_cpu_s = 0;
  std::int64_t frames = 0;
  ui::SceneViewStats scene0, scene1;
};

void print_episodes(const session::Snapshot& snap) {
  std::printf("%-8s %-6s %7s %12s %10s %8s\n", "episode", "kind", "steps", "score", "|a-a^c|",
              "expert");
  for (const auto& e : *snap.episodes) {
    std::printf("%-8lld %-6s %7lld %12.3f %10.3g %8.3f\n", static_cast<long long>(e.episode),
                e.evaluation ? "eval" : "teach", static_cast<long long>(e.steps), e.score, e.diff,
                e.expert_share);
  }
}

void print_loop(const session::Snapshot& snap) {
  const auto& t = snap.timing;
  const std::string target =
      t.target_hz > 0 ? "target " + std::to_string(int(t.target_hz + 0.5)) + " Hz" : "unpaced";
  std::printf("control loop: %.2f Hz (%s%s), %lld ticks, %lld overruns\n", t.rate_hz,
              target.c_str(), t.realtime ? ", SCHED_FIFO" : "", static_cast<long long>(t.ticks),
              static_cast<long long>(t.overruns));
  std::printf("loop jitter: p50 %.3f ms, p99 %.3f ms, worst %.3f ms\n", t.jitter_p50_us / 1e3,
              t.jitter_p99_us / 1e3, t.jitter_worst_us / 1e3);
  std::printf(
      "loop jitter while an epoch trained: p50 %.3f ms, p99 %.3f ms, worst %.3f ms over %lld "
      "ticks\n",
      t.training_jitter_p50_us / 1e3, t.training_jitter_p99_us / 1e3,
      t.training_jitter_worst_us / 1e3, static_cast<long long>(t.training_ticks));
  std::printf("loop tick work: p50 %.3f ms, p99 %.3f ms, worst %.3f ms\n", t.work_p50_us / 1e3,
              t.work_p99_us / 1e3, t.work_worst_us / 1e3);
  std::printf("training: %lld epochs, last loss %.5g, last epoch %.2f s, dataset %lld rows\n",
              static_cast<long long>(snap.training.epoch), snap.training.last_loss,
              snap.training.last_epoch_s, static_cast<long long>(snap.dataset_rows));
}

void print_costs(const Costs& c, const StudioOptions& o) {
  std::printf(
      "gui: %.1f frames/s over %.1f s (display timer %.0f Hz), GUI thread CPU %.1f %% (%.2f ms per "
      "frame), process CPU %.1f %%\n",
      double(c.frames) / c.wall_s, c.wall_s, o.display_hz, 100.0 * c.gui_cpu_s / c.wall_s,
      c.frames > 0 ? 1e3 * c.gui_cpu_s / double(c.frames) : 0.0,
      100.0 * c.process_cpu_s / c.wall_s);
  if (c.scene1.three_d && c.scene1.error.isEmpty()) {
    std::printf(
        "scene view: 3-D (MuJoCo on %s), %.1f frames/s, render thread CPU %.1f %%, last frame "
        "%.1f ms\n",
        qPrintable(c.scene1.renderer), double(c.scene1.frames - c.scene0.frames) / c.wall_s,
        100.0 * (c.scene1.render_cpu_s - c.scene0.render_cpu_s) / c.wall_s,
        c.scene1.last_render_ms);
  } else if (!c.scene1.error.isEmpty()) {
    std::printf("scene view: %s\n", qPrintable(c.scene1.error));
  }
}

// Runs the session's events until the watch ends it; returns its exit code and what it cost.
int run_events(ui::MainWindow& window, session::TeachingLoop& loop, const StudioOptions& o,
               double timeout_s, Screenshots& shots, Costs& costs) {
  QElapsedTimer clock;
  clock.start();
  const double cpu0 = thread_cpu_s(), proc0 = process_cpu_s();
  const std::int64_t frames0 = window.frames();
  costs.scene0 = window.factory().scene_stats();
  UnattendedWatch watch(o, timeout_s);
  int code = 0;
  QEventLoop events;
  QTimer poll;
  poll.setInterval(20);
  QObject::connect(&poll, &QTimer::timeout, [&] {
    const double t = double(clock.nsecsElapsed()) * 1e-9;
    shots.maybe_take(window, t);
    const auto snap = loop.snapshot();
    const int end = watch.check(snap.get(), t);
    if (end < 0) return;
    code = end;
    events.quit();
  });
  poll.start();
  events.exec();
  poll.stop();
  costs.wall_s = double(clock.nsecsElapsed()) * 1e-9;
  costs.gui_cpu_s = thread_cpu_s() - cpu0;
  costs.process_cpu_s = process_cpu_s() - proc0;
  costs.frames = window.frames() - frames0;
  costs.scene1 = window.factory().scene_stats();
  return code;
}

}  // namespace

int run_unattended(ui::MainWindow& window, const StudioOptions& o) {
  const ui::SessionSettings s = unattended_settings(window, o);
  window.set_display_rate(o.display_hz);
  if (!window.start_session(s)) {
    std::fprintf(stderr, "cubedagger-studio: %s\n", qPrintable(window.error_text()));
    return 1;
  }
  session::TeachingLoop* loop = window.loop();
  if (!o.screenshot_dir.isEmpty() && !QDir().mkpath(o.screenshot_dir)) {
    std::fprintf(stderr, "cubedagger-studio: cannot create the screenshot folder '%s'\n",
                 qPrintable(o.screenshot_dir));
    return 1;
  }
  const int episode_steps = loop ? loop->episode_steps() : s.episode_steps;
  print_session_line(s, o, episode_steps);
  wait_for_teacher(*loop, o.pause_wait_s);
  window.start_episode();

  Screenshots shots(o);
  Costs costs;
  int code = run_events(window, *loop, o, unattended_timeout_s(o, episode_steps), shots, costs);
  if (!o.screenshot_dir.isEmpty()) shots.take(window);
  const auto snap = loop->snapshot();
  loop->stop();
  if (!snap) return 1;
  // Everything recorded must be on disk before the run reports success.
  const devices::DeviceStatus recording = loop->recording_status(10.0);
  if (recording.health != devices::Health::kOk &&
      recording.health != devices::Health::kDisconnected) {
    if (code == 0) std::fprintf(stderr, "cubedagger-studio: %s\n", recording.message.c_str());
    code = 1;
  }
  print_episodes(*snap);
  print_loop(*snap);
  print_costs(costs, o);
  if (!o.screenshot_dir.isEmpty())
    std::printf("screenshots: %d in %s\n", shots.count(), qPrintable(o.screenshot_dir));
  std::printf("steering at the end: %s\n", qPrintable(window.weight_bars()->steering_text()));
  std::fflush(stdout);
  return code;
}

}  // namespace cubedagger::studio
