// The replay's figures (docs/gui.md, docs/sessions.md):
//  1. the cost of keeping camera frames: real frames of the simulated scooping robot's onboard
//     camera (640 x 480, the studio's), scaled to 160 px and JPEG-encoded by the recorder's own
//     encode_frame(): bytes per frame and encode time per frame;
//  2. a session the size of 30 scooping episodes (30 x 1800 = 54k steps at the robot's sizes,
//     a frame per step), written directly through the session store;
//  3. seeks at random places, and steps in order (playing), through the replay window's own code:
//     record::SessionReplay::seek (read the step and the frame, decode the frame), then the same
//     through ui::ReplayWindow::seek with a synchronous repaint (what a click on the timeline
//     costs on screen), with the file's pages in the page cache and dropped from it; and the
//     whole-file check the window runs in the background after opening.
// Run: build/bench/bench_replay [--out FILE] [--episodes 30] [--steps 1800] [--every 1]
//      [--seeks 1000] [--keep]     (QT_QPA_PLATFORM=offscreen is set when there is no display)

#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <QApplication>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "cubedagger/random.hpp"
#include "cubedagger/record/frame_codec.hpp"
#include "cubedagger/record/session_replay.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "cubedagger/ui/replay_window.hpp"

using namespace cubedagger;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kState = 902, kHeads = 10, kActions = 6;  // the scooping robot's visual state

struct Args {
  std::string out = (std::filesystem::temp_directory_path() / "bench_replay.cdsession").string();
  int episodes = 30, steps = 1800, every = 1, seeks = 1000, camera_frames = 300;
  bool keep = false;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(k + " needs a value");
      return argv[++i];
    };
    if (k == "--out")
      a.out = next();
    else if (k == "--episodes")
      a.episodes = std::stoi(next());
    else if (k == "--steps")
      a.steps = std::stoi(next());
    else if (k == "--every")
      a.every = std::stoi(next());
    else if (k == "--seeks")
      a.seeks = std::stoi(next());
    else if (k == "--camera-frames")
      a.camera_frames = std::stoi(next());
    else if (k == "--keep")
      a.keep = true;
    else
      throw std::invalid_argument("unknown option " + k + " (see the comment at the top)");
  }
  return a;
}

double ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// CPU time of this thread, ms: the work of a seek, apart from the waits a loaded machine adds.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

struct Stats {
  double median = 0, p99 = 0, worst = 0, mean = 0;
};
Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  s.worst = v.back();
  for (double x : v) s.mean += x / double(v.size());
  return s;
}

// Frames of the robot's onboard camera while the scripted expert scoops.
std::vector<cv::Mat> camera_frames(int count) {
  scoop::ScoopRobot robot;
  scoop::SimCameraConfig cc;
  cc.max_fps = 0;  // a frame per snapshot
  scoop::SimCamera camera(robot, cc);
  scoop::ScoopExpert expert(robot);
  VecF obs;
  Vec action(robot.action_dim());
  robot.reset(1, obs);
  expert.reset();
  camera.start();
  std::vector<cv::Mat> frames;
  devices::Frame f;
  for (int i = 0; i < count; ++i) {
    expert.act(obs, action);
    robot.step(action, obs);
    if (!camera.wait_frame(robot.snapshot_sequence(), f, 10000))
      throw std::runtime_error("the simulated camera gave no frame: " + camera.status().message);
    frames.push_back(f.image.clone());
  }
  camera.stop();
  return frames;
}

struct Encoded {
  std::vector<std::vector<std::uint8_t>> jpeg;
  std::vector<int> width, height;
};

Encoded encode_all(const std::vector<cv::Mat>& frames, const record::FrameOptions& o) {
  Encoded e;
  std::vector<double> t;
  double bytes = 0;
  for (const cv::Mat& m : frames) {
    std::vector<std::uint8_t> jpeg;
    int w = 0, h = 0;
    const auto t0 = Clock::now();
    record::encode_frame(m, o, jpeg, w, h);
    t.push_back(ms(t0, Clock::now()));
    bytes += double(jpeg.size());
    e.jpeg.push_back(std::move(jpeg));
    e.width.push_back(w);
    e.height.push_back(h);
  }
  const Stats s = stats(t);
  std::printf(
      "frame cost: %dx%d camera frame -> %dx%d JPEG q%d: %.0f bytes per frame (mean of "
      "%zu), encode %.2f ms median, %.2f ms worst\n",
      frames[0].cols, frames[0].rows, e.width[0], e.height[0], o.jpeg_quality,
      bytes / double(frames.size()), frames.size(), s.median, s.worst);
  return e;
}

void fill_step(StepRecord& r, Rng& rng) {
  for (int i = 0; i < kState; ++i) r.state[i] = float(rng.normal());
  for (int i = 0; i < kActions; ++i) {
    r.expert_action[i] = rng.uniform(-1, 1);
    r.rho[i] = rng.uniform(0, 2);
    r.p[i] = 1 + 10 * rng.uniform();
    r.agent_action[i] = rng.uniform(-1, 1);
    r.executed[i] = rng.uniform(-1, 1);
  }
  for (Eigen::Index k = 0; k < r.means.size(); ++k) {
    r.means.data()[k] = rng.uniform(-1, 1);
    r.scales.data()[k] = rng.uniform(0, 0.3);
    r.noise.data()[k] = rng.normal();
    r.candidates.data()[k] = rng.uniform(-1, 1);
  }
  double sum = 0;
  for (int k = 0; k <= kHeads; ++k) sum += (r.weights[k] = rng.uniform());
  r.weights /= sum;
}

void write_session(const Args& a, const Encoded& frames, const record::FrameOptions& o) {
  std::filesystem::remove(a.out);
  const auto t0 = Clock::now();
  record::SessionStore store(a.out, record::OpenMode::kReadWrite);
  store.begin_transaction();
  store.set_meta(record::kFrameOptionsKey, record::frame_options_json(o));
  store.commit();
  Rng rng(7);
  StepRecord r;
  r.resize(kHeads, kActions, kState);
  r.has_expert = true;
  r.source = ActionSource::kConsensus;
  double frame_bytes = 0;
  std::size_t next_frame = 0;
  for (int e = 0; e < a.episodes; ++e) {
    record::EpisodeInfo info;
    info.episode = e;
    info.task = "scoop";
    info.method = "C3";
    info.mode = e % 6 == 5 ? "deploy" : "teach";  // an agent-alone evaluation after every five
    info.state_dim = kState;
    info.action_dim = kActions;
    info.heads = kHeads;
    store.begin_transaction();
    store.put_episode(info);
    for (int s = 0; s < a.steps; ++s) {
      r.episode = e;
      r.step = s;
      r.time_s = s / 30.0;
      r.camera_frame = std::int64_t(e) * a.steps + s;
      fill_step(r, rng);
      store.put_step(r, rng.uniform(), info.mode == "teach", 0);
      if (o.every_steps > 0 && s % o.every_steps == 0) {
        const std::size_t i = next_frame++ % frames.jpeg.size();
        record::FrameRow f{e, s, r.camera_frame, frames.width[i], frames.height[i], frames.jpeg[i]};
        frame_bytes += double(f.jpeg.size());
        store.put_frame(f);
      }
    }
    store.end_episode(e, 0, "truncated", double(e % 4));
    store.commit();
  }
  store.close_clean();
  const double total_steps = double(a.episodes) * a.steps;
  const double file_bytes = double(std::filesystem::file_size(a.out));
  std::printf(
      "session: %d episodes x %d steps = %.0f steps (state %d, K %d, |A| %d), a frame every "
      "%d steps: written in %.1f s, %.1f MB, %.0f bytes per step (of which frames %.0f)\n",
      a.episodes, a.steps, total_steps, kState, kHeads, kActions, o.every_steps,
      ms(t0, Clock::now()) / 1000, file_bytes / 1e6, file_bytes / total_steps,
      frame_bytes / total_steps);
}

void drop_from_page_cache(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fdatasync(fd);
  ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED);
  ::close(fd);
}

void print(const char* what, const Stats& s, std::size_t n) {
  std::printf("%-66s median %6.2f ms, p99 %6.2f ms, worst %6.2f ms (%zu)\n", what, s.median, s.p99,
              s.worst, n);
}

void seeks(const Args& a) {
  drop_from_page_cache(a.out);
  auto t0 = Clock::now();
  record::SessionReplay replay(a.out);
  std::printf("open (page cache dropped): %.1f ms for %lld steps, %lld frames\n",
              ms(t0, Clock::now()), static_cast<long long>(replay.size()),
              static_cast<long long>(replay.frame_count()));
  Rng rng(11);
  std::vector<std::int64_t> at(std::size_t(a.seeks));
  for (auto& p : at) p = std::int64_t(rng.below(std::uint64_t(replay.size())));
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 0) drop_from_page_cache(a.out);
    std::vector<double> t;
    for (std::int64_t p : at) {
      t0 = Clock::now();
      const auto s = replay.seek(p);
      t.push_back(ms(t0, Clock::now()));
      if (s.image.empty() && replay.frame_count() > 0) throw std::runtime_error("no frame read");
    }
    print(pass == 0 ? "SessionReplay::seek, random, page cache dropped:"
                    : "SessionReplay::seek, random, page cache warm:",
          stats(t), t.size());
  }
  std::vector<double> t;
  for (std::int64_t p = 0; p < std::min<std::int64_t>(replay.size(), 2000); ++p) {
    t0 = Clock::now();
    replay.seek(p);
    t.push_back(ms(t0, Clock::now()));
  }
  print("SessionReplay::seek, in order (playing):", stats(t), t.size());

  ui::ReplayWindow window;
  window.resize(1280, 860);
  window.show();
  QApplication::processEvents();
  t0 = Clock::now();
  if (!window.open(QString::fromStdString(a.out)))
    throw std::runtime_error(window.error_text().toStdString());
  window.repaint();
  std::printf("ReplayWindow::open and first paint: %.1f ms\n", ms(t0, Clock::now()));
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 0) drop_from_page_cache(a.out);
    // The second pass once the window's background file check has ended.
    while (pass == 1 && window.check_running())
      QApplication::processEvents(QEventLoop::AllEvents, 50);
    std::vector<double> w, cpu;
    for (std::int64_t p : at) {
      t0 = Clock::now();
      const double c0 = thread_cpu_ms();
      window.seek(p);
      window.repaint();
      cpu.push_back(thread_cpu_ms() - c0);
      w.push_back(ms(t0, Clock::now()));
    }
    print(pass == 0 ? "ReplayWindow::seek + repaint, random, cache dropped, check running:"
                    : "ReplayWindow::seek + repaint, random, cache warm, check done:",
          stats(w), w.size());
    print("  of which the GUI thread's CPU time:", stats(cpu), cpu.size());
  }
  // The whole-file check the window runs on a thread of its own after opening.
  drop_from_page_cache(a.out);
  t0 = Clock::now();
  const std::string check = record::SessionReplay::FileCheck(a.out).run();
  std::printf("the window's background file check (page cache dropped): %.1f s, %s\n",
              ms(t0, Clock::now()) / 1000, check.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  if (!std::getenv("DISPLAY") && !std::getenv("QT_QPA_PLATFORM"))
    setenv("QT_QPA_PLATFORM", "offscreen", 1);
  QApplication app(argc, argv);
  try {
    const Args a = parse(argc, argv);
    record::FrameOptions o;
    o.every_steps = a.every;
    const Encoded frames = encode_all(camera_frames(a.camera_frames), o);
    write_session(a, frames, o);
    seeks(a);
    if (!a.keep) std::filesystem::remove(a.out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_replay: %s\n", e.what());
    return 1;
  }
  return 0;
}
