#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <future>
#include <limits>
#include <mutex>
#include <thread>

#include "cubedagger/session/teaching_loop.hpp"
#include "tracking_task.hpp"

using namespace cubedagger;
using namespace cubedagger::session;

namespace {

EngineConfig small_engine(const std::string& method = "C3") {
  EngineConfig c;
  c.policy.heads = 4;
  c.policy.hidden = {16, 16};
  c.method = MethodConfig::by_name(method);
  c.batch_size = 16;
  c.seed = 3;
  return c;
}

SessionParts tracking_parts(int steps = 40, int fail_at = -1) {
  SessionParts p;
  p.environment = std::make_unique<test::TrackingTask>(steps, fail_at);
  p.teacher = std::make_unique<SimulatedExpertTeacher>(std::make_unique<test::TrackingExpert>());
  return p;
}

// A loop that runs `rate_hz` ticks a second of simulated time, as fast as it can (not paced to
// the wall clock).
LoopConfig unpaced(double rate_hz) {
  LoopConfig lc;
  lc.rate_hz = rate_hz;
  lc.realtime = false;
  return lc;
}

// Waits (polling the mailbox, as the GUI does) until `pred` holds for a snapshot.
template <typename Pred>
std::shared_ptr<const Snapshot> wait_for(const TeachingLoop& loop, Pred pred,
                                         double timeout_s = 20) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    auto s = loop.snapshot();
    if (s && pred(*s)) return s;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return nullptr;
}

// An input device whose cable is pulled: it reports the loss as a status.
class UnpluggedDevice final : public devices::InputDevice {
 public:
  std::string name() const override { return "unplugged test device"; }
  void start() override { started = true; }
  void stop() override {}
  devices::InputState latest() const override { return {}; }  // connected = false
  devices::DeviceStatus status() const override {
    return {devices::Health::kDisconnected, "device unplugged: plug it back in"};
  }
  std::atomic<bool> started{false};
};

}  // namespace

TEST(TeachingLoop, AutoModeRunsEpisodesTrainsAndEvaluates) {
  LoopConfig lc;
  lc.rate_hz = 0;  // as fast as possible
  lc.auto_episodes = 3;
  lc.auto_evaluate_every = 3;
  TeachingLoop loop(tracking_parts(), small_engine(), lc);
  std::vector<EpisodeSummary> seen;
  loop.set_episode_sink([&](const EpisodeSummary& s) { seen.push_back(s); });
  int steps = 0;
  loop.set_step_sink([&](const StepRecord&, const Vec&, double) { ++steps; });
  loop.start();
  ASSERT_TRUE(loop.post(Command::kStartEpisode));
  ASSERT_TRUE(loop.wait_finished(60));
  loop.stop();
  auto s = loop.snapshot();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->phase, Phase::kFinished);
  ASSERT_EQ(s->episodes->size(), 4u);  // 3 teaching, 1 evaluation
  EXPECT_FALSE((*s->episodes)[2].evaluation);
  EXPECT_TRUE((*s->episodes)[3].evaluation);
  for (const auto& e : *s->episodes) EXPECT_EQ(e.steps, 40);
  EXPECT_EQ(seen.size(), 4u);
  EXPECT_EQ(steps, 4 * 40);
  EXPECT_EQ(s->dataset_rows, 3 * 40);  // the evaluation episode records nothing
  // Epochs requested while one trains coalesce into one over all rows; the evaluation and the
  // end wait for the last one.
  EXPECT_GE(s->training.epoch, 1);
  EXPECT_FALSE(s->training.running);
  ASSERT_TRUE(s->has_record);
  EXPECT_EQ(s->record.weights.size(), 5);  // K + 1
  EXPECT_EQ(s->record.p.size(), 1);
  EXPECT_EQ(s->task, "tracking");
  EXPECT_EQ(s->method, "C3");
}

SessionParts pose_parts(test::PoseTask** task, int steps = 1000000) {
  SessionParts p;
  auto t = std::make_unique<test::PoseTask>(steps);
  *task = t.get();
  p.environment = std::move(t);
  p.teacher = std::make_unique<SimulatedExpertTeacher>(std::make_unique<test::PoseExpert>());
  return p;
}

// The pose task taught by `teacher`.
SessionParts pose_parts(test::PoseTask** task, std::unique_ptr<Teacher> teacher) {
  SessionParts p = pose_parts(task);
  p.teacher = std::move(teacher);
  return p;
}

// A teacher on the first axis of `device`.
std::unique_ptr<Teacher> device_teacher(std::shared_ptr<devices::InputDevice> device) {
  return std::make_unique<DeviceTeacher>(std::move(device), AxisMap::identity(1));
}

// Waits for the pause that losing the teacher brings; null (the test then fails) if none came.
std::shared_ptr<const Snapshot> paused_as_teacher_lost(const TeachingLoop& loop) {
  auto lost = wait_for(loop, [](const Snapshot& s) { return s.phase == Phase::kPaused; });
  if (lost) {
    EXPECT_EQ(lost->hold, HoldReason::kTeacherLost);
  }
  return lost;
}

// 30 ticks after the teacher was lost: still held where the robot is; null if the loop stalled.
std::shared_ptr<const Snapshot> held_after(const TeachingLoop& loop, const Snapshot& lost,
                                           const test::PoseTask& task) {
  auto later = wait_for(loop, [&](const Snapshot& s) { return s.tick > lost.tick + 30; });
  if (!later) return later;
  EXPECT_EQ(later->hold, HoldReason::kTeacherLost);
  EXPECT_DOUBLE_EQ(later->command[0], task.last_action());
  return later;
}

// Resumes, and waits until the loop is back in `phase` and has stepped on from `from`.
bool resumed_into(TeachingLoop& loop, Phase phase, const Snapshot& from) {
  loop.post(Command::kResume);
  return bool(wait_for(loop, [&](const Snapshot& s) {
    return s.phase == phase && s.episode_step > from.episode_step + 5;
  }));
}

TEST(TeachingLoop, ProtectiveStopHoldsWhereTheRobotIsAndEndsTheEpisodeAsStopped) {
  LoopConfig lc = unpaced(500);
  test::PoseTask* task = nullptr;
  // EV1: the expert acts at first, so the robot moves to 0.6, far from the middle (0).
  TeachingLoop loop(pose_parts(&task), small_engine("EV1"), lc);
  std::vector<EpisodeSummary> ended;
  std::mutex m;
  loop.set_episode_sink([&](const EpisodeSummary& e) {
    std::lock_guard<std::mutex> lock(m);
    ended.push_back(e);
  });
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) {
    return s.phase == Phase::kTeaching && s.command.size() == 1 && s.command[0] > 0.3 &&
           s.episode_step > 10;
  })) << "the expert never moved the robot";
  loop.protective_stop();
  auto held = wait_for(
      loop, [](const Snapshot& s) { return s.protective_stop && s.hold == HoldReason::kStop; });
  ASSERT_TRUE(held);
  const std::int64_t rows = loop.engine().dataset().size();
  EXPECT_GT(rows, 0);
  EXPECT_EQ(held->phase, Phase::kIdle);  // the episode ended at the stop
  // Every tick while latched sends the measured pose: the robot stays where it was, never at the
  // middle of its range, though the expert keeps asking to move.
  for (int i = 0; i < 20; ++i) {
    auto s = wait_for(loop, [&](const Snapshot& x) { return x.tick > held->tick + i; });
    ASSERT_TRUE(s);
    EXPECT_TRUE(s->protective_stop);
    EXPECT_EQ(s->hold, HoldReason::kStop);
    EXPECT_GT(s->command[0], 0.5);
  }
  EXPECT_GT(task->x(), 0.5);
  EXPECT_EQ(loop.engine().dataset().size(), rows);  // nothing recorded while stopped
  // The robot is told it is stopped (a robot over the link gets its protective-stop flag).
  EXPECT_GE(task->stop_ticks(), 20);
  EXPECT_EQ(task->hold_ticks(), 0);
  // Starting, resuming and evaluating are refused while latched; a second stop changes nothing.
  loop.protective_stop();
  loop.post(Command::kStartEpisode);
  loop.post(Command::kEvaluate);
  auto refused = wait_for(loop, [](const Snapshot& s) { return !s.refused.empty(); });
  ASSERT_TRUE(refused);
  EXPECT_NE(refused->refused.find("protective stop is latched"), std::string::npos);
  EXPECT_EQ(refused->phase, Phase::kIdle);
  EXPECT_EQ(refused->teaching_episodes, 0);  // the stopped episode does not count
  EXPECT_EQ(refused->stopped_episodes, 1);
  {
    std::lock_guard<std::mutex> lock(m);
    ASSERT_EQ(ended.size(), 1u);
    EXPECT_TRUE(ended[0].stopped);
    EXPECT_GT(ended[0].steps, 0);
  }
  // Its steps are kept and trained on.
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.training.epoch >= 1; }));
  loop.release_stop();
  auto released = wait_for(loop, [](const Snapshot& s) { return !s.protective_stop; });
  ASSERT_TRUE(released);
  EXPECT_EQ(released->phase, Phase::kIdle);  // releasing starts nothing by itself
  loop.post(Command::kStartEpisode);
  EXPECT_TRUE(wait_for(loop, [](const Snapshot& s) {
    return s.phase == Phase::kTeaching && s.hold == HoldReason::kNone;
  }));
  loop.stop();
}

// A stop pressed while a tick steps the robot shows from the next tick on, with its hold: no
// snapshot says "stopped" beside a tick that still sent the robot a command. The task presses
// the stop inside the 20th step and keeps the next tick (the first hold) waiting while the test
// reads the snapshot the stepping tick published.
TEST(TeachingLoop, AStopPressedDuringATickIsShownWithItsHold) {
  LoopConfig lc = unpaced(500);
  test::PoseTask* task = nullptr;
  TeachingLoop loop(pose_parts(&task), small_engine("EV1"), lc);
  std::atomic<bool> pressed{false}, waiting{false};
  std::promise<void> gate;
  std::shared_future<void> open = gate.get_future().share();
  task->on_step = [&](int steps) {
    if (steps == 20 && !pressed.exchange(true)) loop.protective_stop();
  };
  task->on_stop = [&, first = true]() mutable {
    if (!first) return;
    first = false;
    waiting = true;
    open.wait();
  };
  loop.start();
  loop.post(Command::kStartEpisode);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!waiting && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(waiting) << "the loop never held for the stop";
  const auto stepped = loop.snapshot();  // the tick that pressed the stop, and stepped
  EXPECT_EQ(stepped->hold, HoldReason::kNone);
  EXPECT_FALSE(stepped->protective_stop);
  gate.set_value();
  const auto held = wait_for(loop, [&](const Snapshot& s) { return s.tick > stepped->tick; });
  ASSERT_TRUE(held);
  EXPECT_TRUE(held->protective_stop);
  EXPECT_EQ(held->hold, HoldReason::kStop);
  loop.stop();
}

TEST(TeachingLoop, AStoppedEpisodeDoesNotCountInAutoMode) {
  LoopConfig lc = unpaced(2000);
  lc.auto_episodes = 2;
  TeachingLoop loop(tracking_parts(60), small_engine(), lc);
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.episode_step > 10; }));
  loop.protective_stop();
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.stopped_episodes == 1; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(loop.snapshot()->phase, Phase::kIdle);  // auto mode waits for the release
  loop.release_stop();
  // ... and after it, for the operator: nothing starts by itself.
  const auto released = wait_for(loop, [](const Snapshot& s) { return !s.protective_stop; });
  ASSERT_TRUE(released);
  ASSERT_TRUE(wait_for(loop, [&](const Snapshot& s) { return s.tick > released->tick + 100; }));
  EXPECT_EQ(loop.snapshot()->phase, Phase::kIdle);
  EXPECT_EQ(loop.snapshot()->episodes->size(), 1u);
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(loop.wait_finished(60));
  auto s = loop.snapshot();
  loop.stop();
  ASSERT_EQ(s->episodes->size(), 3u);
  EXPECT_TRUE((*s->episodes)[0].stopped);
  EXPECT_EQ(s->teaching_episodes, 2);
  EXPECT_EQ(s->stopped_episodes, 1);
}

TEST(TeachingLoop, PauseHoldsTheRobotWhileThePhysicsRuns) {
  LoopConfig lc = unpaced(1000);
  test::PoseTask* task = nullptr;
  TeachingLoop loop(pose_parts(&task, 100000), small_engine(), lc);
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.episode_step > 5; }));
  loop.post(Command::kPause);
  auto paused = wait_for(loop, [](const Snapshot& s) { return s.phase == Phase::kPaused; });
  ASSERT_TRUE(paused);
  EXPECT_EQ(paused->pause_reason, "paused by the operator");
  const int physics_before = task->steps_taken();
  const std::int64_t rows = loop.engine().dataset().size();
  auto later = wait_for(loop, [&](const Snapshot& s) { return s.tick > paused->tick + 20; });
  ASSERT_TRUE(later);
  EXPECT_EQ(later->episode_step, paused->episode_step);
  EXPECT_EQ(later->hold, HoldReason::kPaused);
  EXPECT_DOUBLE_EQ(later->command[0], task->last_action());
  EXPECT_GT(task->steps_taken(), physics_before + 10);  // the robot does not freeze
  EXPECT_LE(loop.engine().dataset().size(), rows + 1);
  EXPECT_GE(later->episode_held_ticks, 20);
  EXPECT_GE(task->hold_ticks(), 20);  // a hold, not a stop
  EXPECT_EQ(task->stop_ticks(), 0);
  loop.post(Command::kResume);
  EXPECT_TRUE(
      wait_for(loop, [&](const Snapshot& s) { return s.episode_step > paused->episode_step; }));
  loop.post(Command::kEndEpisode);
  auto ended = wait_for(loop, [](const Snapshot& s) { return s.phase == Phase::kIdle; });
  ASSERT_TRUE(ended);
  ASSERT_EQ(ended->episodes->size(), 1u);
  EXPECT_EQ(ended->teaching_episodes, 1);
  loop.stop();
}

// An input device whose connection the test controls.
class SwitchableDevice final : public devices::InputDevice {
 public:
  std::string name() const override { return "switchable test device"; }
  void start() override {}
  void stop() override {}
  devices::InputState latest() const override {
    devices::InputState s;
    s.connected = connected.load();
    s.axes[0] = s.connected ? 0.6 : 0.0;
    return s;
  }
  devices::DeviceStatus status() const override {
    if (connected.load()) return {devices::Health::kOk, "connected"};
    return {devices::Health::kDisconnected, "device unplugged: plug it back in"};
  }
  std::atomic<bool> connected{true};
};

TEST(TeachingLoop, LosingTheTeacherPausesAndHoldsAndTheAgentNeverTakesOver) {
  auto device = std::make_shared<SwitchableDevice>();
  test::PoseTask* task = nullptr;
  std::atomic<int> without_expert{0}, recorded{0};
  TeachingLoop loop(pose_parts(&task, device_teacher(device)), small_engine(), unpaced(1000));
  loop.set_step_sink([&](const StepRecord& r, const Vec&, double) {
    ++recorded;
    if (!r.has_expert) ++without_expert;
  });
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.episode_step > 20; }));
  device->connected = false;  // unplugged mid-episode
  auto lost = paused_as_teacher_lost(loop);
  ASSERT_TRUE(lost);
  EXPECT_NE(lost->pause_reason.find("teacher lost: device unplugged"), std::string::npos)
      << lost->pause_reason;
  const std::int64_t rows = loop.engine().dataset().size();
  const int recorded_then = recorded.load();
  const int physics_then = task->steps_taken();
  // The robot holds where it is (not at the middle, not where the agent would send it).
  auto later = held_after(loop, *lost, *task);
  ASSERT_TRUE(later);
  EXPECT_GT(task->x(), 0.3);
  EXPECT_GT(task->steps_taken(), physics_then + 20);
  EXPECT_EQ(loop.engine().dataset().size(), rows);
  EXPECT_EQ(recorded.load(), recorded_then);
  // Resuming while the teacher is still away pauses again, with the reason.
  loop.post(Command::kResume);
  auto still = wait_for(loop, [&](const Snapshot& s) { return s.tick > later->tick + 5; });
  ASSERT_TRUE(still);
  EXPECT_EQ(still->phase, Phase::kPaused);
  EXPECT_NE(still->pause_reason.find("teacher lost"), std::string::npos);
  device->connected = true;
  ASSERT_TRUE(resumed_into(loop, Phase::kTeaching, *still));
  loop.stop();
  EXPECT_EQ(without_expert.load(), 0);  // no step without a teacher was ever recorded
}

// A simulated expert's teacher that goes wrong while its switch is on: `faulty_act` answers in
// its place (it may ask the expert first).
class FaultyTeacher final : public Teacher {
 public:
  using Act = std::function<bool(Teacher& expert, const VecF&, Vec&, bool&)>;
  FaultyTeacher(std::string name, std::unique_ptr<Expert> expert,
                std::shared_ptr<std::atomic<bool>> on, Act faulty_act)
      : name_(std::move(name)),
        inner_(std::move(expert)),
        on_(std::move(on)),
        faulty_act_(std::move(faulty_act)) {}
  std::string name() const override { return name_; }
  bool act(const VecF& observation, Vec& action, bool& gate) override {
    if (on_->load()) return faulty_act_(inner_, observation, action, gate);
    return inner_.act(observation, action, gate);
  }
  devices::DeviceStatus status() const override { return inner_.status(); }

 private:
  std::string name_;
  SimulatedExpertTeacher inner_;
  std::shared_ptr<std::atomic<bool>> on_;
  Act faulty_act_;
};

// A teacher whose act() throws (a simulated teacher's own physics failing, a driver error).
std::unique_ptr<Teacher> throwing_teacher(std::shared_ptr<std::atomic<bool>> fail) {
  return std::make_unique<FaultyTeacher>(
      "throwing teacher", std::make_unique<test::TrackingExpert>(), std::move(fail),
      [](Teacher&, const VecF&, Vec&, bool&) -> bool {
        throw std::runtime_error("its model went unstable at t = 1.5 s");
      });
}

TEST(TeachingLoop, ATeacherThatThrowsIsATeacherLostNotACrash) {
  auto fail = std::make_shared<std::atomic<bool>>(false);
  test::PoseTask* task = nullptr;
  std::atomic<int> recorded{0};
  TeachingLoop loop(pose_parts(&task, throwing_teacher(fail)), small_engine(), unpaced(1000));
  loop.set_step_sink([&](const StepRecord&, const Vec&, double) { ++recorded; });
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.episode_step > 20; }));
  fail->store(true);
  auto lost = paused_as_teacher_lost(loop);
  ASSERT_TRUE(lost);
  EXPECT_NE(lost->pause_reason.find(
                "teacher failed: throwing teacher: its model went unstable at t = 1.5 s"),
            std::string::npos)
      << lost->pause_reason;
  const std::int64_t rows = loop.engine().dataset().size();
  const int recorded_then = recorded.load();
  // The loop still runs and holds the robot where it is; nothing more is learned or recorded.
  auto later = held_after(loop, *lost, *task);
  ASSERT_TRUE(later);
  EXPECT_EQ(loop.engine().dataset().size(), rows);
  EXPECT_EQ(recorded.load(), recorded_then);
  // Once the teacher works again, resuming teaches on.
  fail->store(false);
  ASSERT_TRUE(resumed_into(loop, Phase::kTeaching, *later));
  loop.stop();
}

// An agent-alone run needs the operator as teaching does: unplugged, the run pauses as a teacher
// lost and the robot holds; it used to go on with nobody watching.
TEST(TeachingLoop, AnAgentAloneRunPausesAndHoldsWhenTheOperatorIsLost) {
  auto device = std::make_shared<SwitchableDevice>();
  test::PoseTask* task = nullptr;
  TeachingLoop loop(pose_parts(&task, device_teacher(device)), small_engine(), unpaced(1000));
  loop.start();
  loop.post(Command::kEvaluate);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) {
    return s.phase == Phase::kEvaluating && s.episode_step > 20;
  }));
  device->connected = false;  // unplugged while the agent drives
  auto lost = paused_as_teacher_lost(loop);
  ASSERT_TRUE(lost);
  EXPECT_NE(lost->pause_reason.find("teacher lost: device unplugged"), std::string::npos)
      << lost->pause_reason;
  EXPECT_NE(lost->pause_reason.find("the agent acts alone only while the operator is present"),
            std::string::npos);
  auto later = held_after(loop, *lost, *task);
  ASSERT_TRUE(later);
  EXPECT_EQ(later->episode_step, lost->episode_step);  // the agent is not stepped
  // Resuming while the operator is still away pauses again; back, the run goes on.
  loop.post(Command::kResume);
  auto still = wait_for(loop, [&](const Snapshot& s) { return s.tick > later->tick + 5; });
  ASSERT_TRUE(still);
  EXPECT_EQ(still->phase, Phase::kPaused);
  device->connected = true;
  ASSERT_TRUE(resumed_into(loop, Phase::kEvaluating, *still));
  loop.stop();
  EXPECT_EQ(loop.engine().dataset().size(), 0);  // an agent-alone run records nothing
}

TEST(TeachingLoop, AnAgentAloneRunWithoutTheOperatorNeverStarts) {
  auto device = std::make_shared<UnpluggedDevice>();
  test::PoseTask* task = nullptr;
  TeachingLoop loop(pose_parts(&task, device_teacher(device)), small_engine(), unpaced(1000));
  loop.start();
  loop.post(Command::kEvaluate);
  auto s = wait_for(loop, [](const Snapshot& x) { return x.episode_held_ticks > 10; });
  loop.stop();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->phase, Phase::kPaused);
  EXPECT_EQ(s->hold, HoldReason::kTeacherLost);
  EXPECT_FALSE(s->has_record);  // the agent was never stepped
  EXPECT_EQ(s->episode_step, 0);
}

// A teacher that answers NaN (a driver's bad decode, a simulated teacher's blown-up model).
std::unique_ptr<Teacher> nan_teacher(std::shared_ptr<std::atomic<bool>> nan) {
  return std::make_unique<FaultyTeacher>(
      "nan teacher", std::make_unique<test::PoseExpert>(), std::move(nan),
      [](Teacher& expert, const VecF& observation, Vec& action, bool& gate) {
        const bool ok = expert.act(observation, action, gate);
        action.setConstant(std::numeric_limits<double>::quiet_NaN());
        return ok;
      });
}

// A non-finite teacher action pauses as a teacher lost; it used to hand the step to the agent
// (the engine's deployment rule on a step without an expert).
TEST(TeachingLoop, ANonFiniteTeacherActionPausesAsATeacherLost) {
  auto nan = std::make_shared<std::atomic<bool>>(false);
  test::PoseTask* task = nullptr;
  std::atomic<int> without_expert{0};
  TeachingLoop loop(pose_parts(&task, nan_teacher(nan)), small_engine("EV1"), unpaced(1000));
  loop.set_step_sink([&](const StepRecord& r, const Vec&, double) {
    if (!r.has_expert) ++without_expert;
  });
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.episode_step > 20; }));
  nan->store(true);
  auto lost = paused_as_teacher_lost(loop);
  ASSERT_TRUE(lost);
  EXPECT_NE(lost->pause_reason.find("nan teacher gave a non-finite action"), std::string::npos)
      << lost->pause_reason;
  const std::int64_t rows = loop.engine().dataset().size();
  auto later = wait_for(loop, [&](const Snapshot& s) { return s.tick > lost->tick + 30; });
  ASSERT_TRUE(later);
  EXPECT_EQ(later->episode_step, lost->episode_step);
  EXPECT_DOUBLE_EQ(later->command[0], task->last_action());
  EXPECT_EQ(loop.engine().dataset().size(), rows);
  loop.stop();
  EXPECT_EQ(without_expert.load(), 0);
}

TEST(TeachingLoop, AnAbsentTeacherFromTheStartNeverLetsTheAgentAct) {
  auto device = std::make_shared<UnpluggedDevice>();
  SessionParts p;
  p.environment = std::make_unique<test::TrackingTask>(30);
  p.teacher = device_teacher(device);
  LoopConfig lc = unpaced(1000);
  TeachingLoop loop(std::move(p), small_engine(), lc);
  loop.start();
  EXPECT_TRUE(device->started.load());
  loop.post(Command::kStartEpisode);
  auto s = wait_for(loop, [](const Snapshot& x) { return x.episode_held_ticks > 10; });
  loop.stop();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->phase, Phase::kPaused);
  EXPECT_EQ(s->teacher_status.health, devices::Health::kDisconnected);
  EXPECT_NE(s->pause_reason.find("unplugged"), std::string::npos);
  EXPECT_TRUE(s->has_input);
  EXPECT_FALSE(s->input.connected);
  EXPECT_EQ(s->dataset_rows, 0);
  EXPECT_FALSE(s->has_record);    // the agent was never stepped
  EXPECT_EQ(s->command[0], 0.0);  // the tracking task's hold: no motion
}

// A state builder that has no state every third tick (a late camera frame).
class GappyState final : public StateBuilder {
 public:
  std::string name() const override { return "gappy"; }
  int state_dim() const override { return 3; }
  bool build(const VecF& obs, VecF& state, std::int64_t& frame) override {
    frame = -1;
    if (++n_ % 3 == 0) return false;
    state = obs;
    return true;
  }

 private:
  int n_ = 0;
};

TEST(TeachingLoop, TicksWithoutAStateHoldAndAreCounted) {
  test::PoseTask* task = nullptr;
  SessionParts p = pose_parts(&task, 60);
  p.state = std::make_unique<GappyState>();
  LoopConfig lc;
  lc.rate_hz = 0;
  lc.auto_episodes = 1;
  TeachingLoop loop(std::move(p), small_engine("EV1"), lc);
  std::atomic<int> recorded{0};
  loop.set_step_sink([&](const StepRecord&, const Vec&, double) { ++recorded; });
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(loop.wait_finished(30));
  loop.stop();
  auto s = loop.snapshot();
  ASSERT_EQ(s->episodes->size(), 1u);
  const EpisodeSummary& e = (*s->episodes)[0];
  EXPECT_EQ(e.steps, 60);
  EXPECT_EQ(e.no_command_ticks, 20);
  EXPECT_EQ(e.held_ticks, 20);
  EXPECT_EQ(s->session_no_command_ticks, 20);
  EXPECT_EQ(recorded.load(), 40);
  EXPECT_EQ(s->dataset_rows, 40);
  // With a zero command on those ticks the robot would have been pulled back to the middle of
  // its range; holding, it settles at the target.
  EXPECT_NEAR(task->x(), 0.6, 0.05);
}

// A robot over the link reports its measured state back; a report older than the link's hold
// time is a late input: the tick holds with "robot state late" and counts it.
TEST(TeachingLoop, ALateRobotStateHolds) {
  test::PoseTask* task = nullptr;
  SessionParts p = pose_parts(&task);
  auto age = std::make_shared<std::atomic<double>>(0.01);
  p.robot_state_age_s = [age] { return age->load(); };
  p.robot_state_max_age_s = 0.1;
  LoopConfig lc = unpaced(1000);
  TeachingLoop loop(std::move(p), small_engine("EV1"), lc);
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) {
    return s.phase == Phase::kTeaching && s.hold == HoldReason::kNone && s.episode_step > 10;
  }));
  age->store(0.25);
  auto late =
      wait_for(loop, [](const Snapshot& s) { return s.hold == HoldReason::kRobotStateLate; });
  ASSERT_TRUE(late);
  EXPECT_STREQ(to_string(late->hold), "robot state late");
  EXPECT_DOUBLE_EQ(late->command[0], task->last_action());  // the hold, not a command
  const std::int64_t rows = loop.engine().dataset().size();
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) {
    return s.episode_held_by_reason[std::size_t(HoldReason::kRobotStateLate)] > 20;
  }));
  EXPECT_EQ(loop.engine().dataset().size(), rows);
  age->store(-1);  // no report yet: the link itself holds until the robot answers
  EXPECT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.hold == HoldReason::kNone; }));
  age->store(0.02);
  EXPECT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.hold == HoldReason::kNone; }));
  loop.stop();
}

TEST(TeachingLoop, EnvironmentErrorBecomesAFaultStatus) {
  LoopConfig lc;
  lc.rate_hz = 0;
  lc.auto_episodes = 2;
  TeachingLoop loop(tracking_parts(40, 10), small_engine(), lc);
  loop.start();
  loop.post(Command::kStartEpisode);
  EXPECT_FALSE(loop.wait_finished(30));  // a fault ends the wait with false
  auto s = loop.snapshot();
  EXPECT_EQ(s->phase, Phase::kFault);
  EXPECT_EQ(s->environment_status.health, devices::Health::kFailed);
  EXPECT_NE(s->environment_status.message.find("physics error at step 10"), std::string::npos);
  EXPECT_NE(s->environment_status.message.find("start a new episode"), std::string::npos);
  loop.stop();
}

TEST(TeachingLoop, PacedLoopReportsItsRateAndJitter) {
  LoopConfig lc;
  lc.rate_hz = 100;
  TeachingLoop loop(tracking_parts(100000), small_engine(), lc);
  loop.start();
  loop.post(Command::kStartEpisode);
  auto s = wait_for(
      loop, [](const Snapshot& x) { return x.timing.ticks > 60; }, 10);
  loop.stop();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->timing.target_hz, 100);
  EXPECT_GT(s->timing.rate_hz, 0);
  EXPECT_GE(s->timing.jitter_worst_us, s->timing.jitter_p99_us);
  EXPECT_GE(s->timing.jitter_p99_us, s->timing.jitter_p50_us);
}

TEST(TeachingLoop, JobsRunBetweenEpisodesAndPolicyCopies) {
  LoopConfig lc = unpaced(500);
  TeachingLoop loop(tracking_parts(20), small_engine(), lc);
  loop.start();
  std::atomic<int> ran{0};
  std::atomic<bool> in_episode_when_run{true};
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.phase == Phase::kTeaching; }));
  loop.run_between_episodes([&](Engine& e) {
    in_episode_when_run = loop.snapshot()->phase == Phase::kTeaching;
    ran = int(e.dataset().size());
  });
  ASSERT_TRUE(
      wait_for(loop, [&](const Snapshot& s) { return s.phase == Phase::kIdle && ran.load() > 0; }));
  EXPECT_FALSE(in_episode_when_run.load());
  EXPECT_EQ(ran.load(), 20);
  const PolicyFile f = loop.policy_file();
  EXPECT_EQ(f.policy.config().state_dim, 3);
  EXPECT_EQ(f.method, "C3");
  loop.stop();
}

// A dataset replace or a policy install waits, queued, for the epochs to end; the loop ticks on
// meanwhile and never waits for training (it used to: load_policy waited on the loop thread, and
// a replace between two passes made the training thread throw).
TEST(TeachingLoop, JobsThatNeedTrainingIdleWaitForTheEpochsWithoutBlockingTheLoop) {
  LoopConfig lc = unpaced(500);
  EngineConfig ec = small_engine();
  ec.epochs_per_episode = 3000;  // a while (about a second) of training after the episode
  TeachingLoop loop(tracking_parts(200), ec, lc);
  loop.start();
  loop.post(Command::kStartEpisode);
  ASSERT_TRUE(wait_for(loop, [](const Snapshot& s) { return s.episodes->size() == 1u; }));
  ASSERT_FALSE(loop.engine().training_idle()) << "the epochs ended before the test could look";
  const std::int64_t tick0 = loop.snapshot()->tick;
  std::atomic<bool> ran{false}, idle_when_run{false};
  std::atomic<int> done_calls{0};
  std::string error = "not called";
  std::mutex m;
  Engine::PreparedPolicy prepared = loop.engine().prepare_policy(loop.engine().policy_file());
  auto empty = std::make_shared<Dataset>(3, 1);
  loop.run_when_training_idle(
      [&, empty](Engine& e) {
        idle_when_run = e.training_idle();
        e.replace_dataset(*empty);
        e.install_policy(std::move(prepared));
        ran = true;
      },
      [&](const std::string& why) {
        std::lock_guard<std::mutex> lock(m);
        error = why;
        ++done_calls;
      });
  std::int64_t ticks_while_training = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!ran.load() && std::chrono::steady_clock::now() < until) {
    if (!loop.engine().training_idle() && !ran.load())
      ticks_while_training = loop.snapshot()->tick - tick0;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(ran.load());
  EXPECT_TRUE(idle_when_run.load());
  EXPECT_GT(ticks_while_training, 20) << "the loop did not tick while the epochs trained";
  ASSERT_TRUE(wait_for(loop, [&](const Snapshot& s) { return s.dataset_rows == 0; }));
  {
    std::lock_guard<std::mutex> lock(m);
    EXPECT_EQ(done_calls.load(), 1);
    EXPECT_EQ(error, "");
  }
  EXPECT_EQ(empty->size(), 200);  // the old rows came back
  EXPECT_TRUE(loop.snapshot()->training.error.empty());
  loop.stop();
}

TEST(TeachingLoop, RefusesPartsThatDoNotFit) {
  EngineConfig bad = small_engine();
  bad.policy.state_dim = 7;
  try {
    TeachingLoop loop(tracking_parts(), bad, LoopConfig{});
    FAIL() << "a state size mismatch was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("states of 7 dimensions"), std::string::npos) << e.what();
  }
  LoopConfig fast;
  fast.rate_hz = -1;
  EXPECT_THROW(TeachingLoop(tracking_parts(), small_engine(), fast), std::invalid_argument);
  SessionParts none;
  EXPECT_THROW(TeachingLoop(std::move(none), small_engine(), LoopConfig{}), std::invalid_argument);
  EXPECT_THROW(AxisMap::identity(17), std::invalid_argument);
}
