#include "studio_factory.hpp"

#include <array>
#include <chrono>
#include <future>
#include <optional>
#include <stdexcept>

#include "cubedagger/ui/keyboard_input.hpp"
#include "scene_painter.hpp"
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
#include "scene_renderer.hpp"
#endif

#ifdef CUBEDAGGER_STUDIO_HAS_SIM
#include "cubedagger/sim/tasks.hpp"
#endif
#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
#include "cubedagger/devices/linked_robot.hpp"
#include "cubedagger/devices/robot_profile.hpp"
#include "cubedagger/devices/video_camera.hpp"
#include "cubedagger/scoop/protocol.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "cubedagger/session/camera_visual_state.hpp"
#include "cubedagger/teachers/scoop_person.hpp"
#include "cubedagger/vision/encoder.hpp"
#include "lockstep_visual_state.hpp"
#endif
#ifdef CUBEDAGGER_STUDIO_HAS_SIM
#include "cubedagger/sim/mujoco_task.hpp"
#endif
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
#include "cubedagger/record/session_tools.hpp"
#include "session_recording.hpp"
#include "session_results.hpp"
#endif
#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
#include "cubedagger/devices/spacemouse.hpp"
#include "cubedagger/teachers/simulated_human.hpp"
#include "cubedagger/ui/spacemouse_dialog.hpp"
#endif

namespace cubedagger::studio {
#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
using devices::link::LinkedRobot;
using devices::link::LinkedRobotConfig;
#endif
#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
using ui::RawSpaceMouseInput;
using ui::SpaceMouseDialog;
#endif
namespace {

#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
// A simulated person at the controls: the task's expert seen through a reaction delay and noise,
// through the same input path as a SpaceMouse.
class SimulatedHumanTeacher final : public session::Teacher {
 public:
  SimulatedHumanTeacher(std::shared_ptr<Expert> expert, int action_dim,
                        const teachers::SimulatedHumanOptions& options)
      : human_(std::make_shared<teachers::SimulatedHuman>(std::move(expert), action_dim, options)) {
  }
  std::string name() const override { return human_->name(); }
  void start() override { human_->start(); }
  void stop() override { human_->stop(); }
  void reset() override { human_->reset(); }
  bool act(const VecF& observation, Vec& action, bool& gate) override {
    human_->observe(observation);
    const Vec a = human_->last_action();
    if (a.size() != action.size()) return false;
    action = a;
    gate = true;
    return true;
  }
  devices::DeviceStatus status() const override { return human_->status(); }
  std::optional<devices::InputState> input() const override { return human_->latest(); }

 private:
  std::shared_ptr<teachers::SimulatedHuman> human_;
};

// The simulated operator on a robot whose action is the target's rate: its deflection is the
// rate, the label, as a SpaceMouse's is; it aims at its expert's goal from the target the robot
// observes (the scooping robot's observation is its normalised target).
class OperatorRateTeacher final : public session::Teacher {
 public:
  OperatorRateTeacher(std::shared_ptr<teachers::SimulatedOperator> op, int action_dim)
      : op_(op), device_(std::move(op), session::AxisMap::identity(action_dim)) {}
  std::string name() const override { return device_.name(); }
  void start() override { device_.start(); }
  void stop() override { device_.stop(); }
  void reset() override { op_->reset(); }
  bool act(const VecF& observation, Vec& action, bool& gate) override {
    op_->observe(observation, observation.cast<double>());
    return device_.act(observation, action, gate);
  }
  devices::DeviceStatus status() const override { return device_.status(); }
  bool present() const override { return device_.present(); }
  std::optional<devices::InputState> input() const override { return device_.input(); }

 private:
  std::shared_ptr<teachers::SimulatedOperator> op_;
  session::DeviceTeacher device_;
};
#endif

#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
// The simulated person (docs/person.md): one step of its model per tick (the step clock), its
// own target restarted from the robot's after every hold. A throw pauses as a lost teacher.
class PersonSessionTeacher final : public session::Teacher {
 public:
  explicit PersonSessionTeacher(std::unique_ptr<teachers::PersonTeacher> person)
      : person_(std::move(person)) {}
  std::string name() const override { return person_->name(); }
  void reset() override { person_->reset(); }
  bool act(const VecF& observation, Vec& action, bool& gate) override {
    person_->act(observation, action);
    gate = true;
    return true;
  }
  devices::DeviceStatus status() const override {
    return {devices::Health::kOk, "simulated person (docs/person.md)"};
  }
  void observe_command(const Vec& /*command*/, bool restart) override {
    if (restart) person_->restart();
  }

 private:
  std::unique_ptr<teachers::PersonTeacher> person_;
};
#endif

// A six-axis teacher for this environment: a robot whose action is a pose target is driven by
// rate control (the deflection moves the target, a released device holds it), any other by
// the deflection itself.
// `max_rate_per_s` (normalised units per second at a rate action of 1, the scooping robot's speed
// limits): with rate actions the deflection is the action, scaled so that a full one moves the
// target at `speed` (units/s), as with target poses; empty keeps the deflection as it is.
std::unique_ptr<session::Teacher> device_teacher(std::shared_ptr<devices::InputDevice> device,
                                                 const Environment& env,
                                                 const std::array<double, 6>& speed,
                                                 const Vec& max_rate_per_s = Vec()) {
  const int dims = env.action_dim();
  session::AxisMap map = session::AxisMap::identity(dims);
  if (!env.action_is_target()) {
    if (max_rate_per_s.size() == dims)
      map = session::AxisMap::rate_speed(
          std::vector<double>(speed.begin(), speed.begin() + dims),
          std::vector<double>(max_rate_per_s.data(), max_rate_per_s.data() + dims));
    return std::make_unique<session::DeviceTeacher>(device, map);
  }
  session::RateControl rate;
  rate.speed.assign(speed.begin(), speed.begin() + dims);
  rate.period_s = env.control_period_s();
  return std::make_unique<session::RateTeacher>(std::move(device), std::move(map), rate);
}

}  // namespace

struct StudioFactory::Scene {
  std::unique_ptr<ScenePainter> painter;   // 2-D fallback where no 3-D view can be made
  std::shared_ptr<const void> keep_alive;  // the model the painter reads (scooping robot)
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
  std::unique_ptr<SceneRenderer> renderer;
#endif
  std::uint64_t serial = 0;
  QImage last;
};

StudioFactory::StudioFactory() = default;
StudioFactory::~StudioFactory() = default;

QStringList StudioFactory::tasks() const {
  QStringList out;
#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
  out << QStringLiteral("scoop");
#endif
#ifdef CUBEDAGGER_STUDIO_HAS_SIM
  for (const auto& t : sim::task_names()) out << QString::fromStdString(t);
#endif
  return out;
}

QStringList StudioFactory::teachers() const {
  QStringList out{QStringLiteral("expert")};
#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
  out << QStringLiteral("human") << QStringLiteral("operator") << QStringLiteral("spacemouse");
#endif
  out << QStringLiteral("keyboard");
#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
  out << QStringLiteral("person");
#endif
  return out;
}

// What a session's environment offers the teachers: its experts, its speed limits, and the
// simulated person where the simulated scooping robot runs.
struct StudioFactory::TeacherSources {
  Vec max_rate_per_s;  ///< the scooping robot's speed limits in normalised units per second
  std::function<std::unique_ptr<Expert>()> make_expert;
  std::function<std::unique_ptr<Expert>()> make_goal_expert;  ///< the operator's aim, if other
  /// The simulated human's expert for a reaction delay of this many control periods, if it is
  /// not make_expert's.
  std::function<std::unique_ptr<Expert>(int)> make_human_expert;
  std::function<std::unique_ptr<session::Teacher>()> make_person;  ///< the simulated robot only
};

namespace {

#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
// What a resumed session's file did not store, with the values it continues with ("" when it
// stored everything).
std::string resume_note(const RecordedSession& recorded, const std::string& task) {
  std::vector<std::string> missing;
  for (const std::string& m : recorded.not_stored) {
    if (m == "action space" && task == "scoop") missing.push_back(m + " (target pose)");
    if (m == "beta of the beta-NLL") missing.push_back(m + " (0, the Gaussian NLL)");
    if (m == "passes per episode") missing.push_back(m + " (1)");
    if (m == "input normalisation") missing.push_back(m + " (every-epoch)");
    if (m == "bias correction") missing.push_back(m + " (step)");
  }
  if (missing.empty()) return {};
  std::string list;
  for (std::size_t i = 0; i < missing.size(); ++i)
    list += (i == 0 ? "" : i + 1 == missing.size() ? " and " : ", ") + missing[i];
  return "The session file was recorded before the studio stored its " + list +
         ": the session continues with these, the values the studio used then.";
}

// Resuming a recorded session: its engine configuration, and episode e of this run continues
// the file's episodes (its index and its seed follow on).
void continue_recorded(const RecordedSession& recorded, const std::string& path,
                       const std::string& task, EngineConfig& engine, session::LoopConfig& loop) {
  if (recorded.task != task)
    throw std::invalid_argument("'" + path + "' was recorded on '" + recorded.task + "', not on '" +
                                task + "'");
  EngineConfig from_file = recorded.config;
  from_file.training = TrainingMode::kBackground;
  from_file.policy.state_dim = 0;  // the loop fills in the sizes of this session's parts
  from_file.policy.action_dim = 0;
  engine = from_file;
  loop.seed += std::uint64_t(recorded.next_episode);
}
#endif

#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
// The scooping robot's camera and visual state. Its camera (the simulated robot's onboard
// camera, or a device, file or stream through OpenCV) delivers frames on a thread of its own,
// the visual state is encoded on another, the loop only copies the newest one. Lockstep takes
// scoop-study's trial 0: its camera, its seeds and its engine seed, one frame per step.
void scoop_visual_state(const ui::SessionSettings& settings, const scoop::ScoopRobot& r,
                        session::SessionParts& parts, session::LoopConfig& loop,
                        EngineConfig& engine) {
  std::shared_ptr<devices::Camera> camera;
  if (settings.lockstep && (!settings.camera.isEmpty() || !settings.robot.isEmpty()))
    throw std::invalid_argument(
        "lockstep runs the simulated scooping robot with its onboard camera only: leave out "
        "--robot and --camera, or --lockstep");
  if (!settings.camera.isEmpty()) {
    camera = std::make_shared<devices::VideoCamera>(settings.camera.toStdString());
  } else if (settings.robot.isEmpty()) {
    camera = std::make_shared<scoop::SimCamera>(r);
  } else {
    throw std::invalid_argument(
        "a robot over the link needs its camera: give the camera's device index, file or "
        "stream URL (--camera, or Camera in the session dialog)");
  }
  if (settings.lockstep) {
    scoop::SimCameraConfig cc;
    cc.width = scoop::kProtocolCameraWidth;
    cc.height = scoop::kProtocolCameraHeight;
    cc.max_fps = 0;
    auto sim = std::make_shared<scoop::SimCamera>(r, cc);
    camera = sim;
    parts.state = std::make_unique<LockstepVisualState>(
        r, sim,
        std::make_unique<vision::VisualStatePipeline>(
            vision::make_encoder(settings.encoder.toStdString())),
        60000);
    const std::uint64_t seed = std::uint64_t(settings.seed);
    loop.episode_seed = [seed](std::int64_t n, bool evaluation) {
      return evaluation ? scoop::protocol_test_seed(seed, 0, int(n))
                        : scoop::protocol_teaching_seed(seed, 0, int(n));
    };
    engine.seed = scoop::protocol_engine_seed(seed, 0);
  } else {
    auto visual = std::make_unique<session::CameraVisualState>(
        camera, std::make_unique<vision::VisualStatePipeline>(
                    vision::make_encoder(settings.encoder.toStdString())));
    // A frame older than this holds the robot ("camera frame late"); 0 derives it.
    visual->set_max_frame_age_s(settings.frame_age_bound_ms / 1000.0);
    parts.state = std::move(visual);
  }
  parts.camera = camera;
}

// The link to a real robot: targets in the simulated robot's pose bounds, from its home pose,
// or within the robot's profile.
LinkedRobotConfig linked_robot_config(const ui::SessionSettings& settings,
                                      scoop::ScoopRobot& robot) {
  const auto [host, port] = settings.robot_address();
  LinkedRobotConfig lc;
  lc.host = host.toStdString();
  lc.port = port;
  lc.key_file = settings.robot_key.toStdString();
  lc.episode_steps = robot.episode_steps();
  // A real robot takes one action per tick of the loop: its period is the loop's, so that
  // the speed limits (per second) hold whatever the rate.
  if (!(settings.rate_hz > 0))
    throw std::invalid_argument(
        "a robot over the link needs a fixed control rate (1..2000 Hz): 'as fast as "
        "possible' would move it as fast as the loop runs");
  lc.control_period_s = 1.0 / settings.rate_hz;
  lc.lower = robot.pose_lower();
  lc.upper = robot.pose_upper();
  if (!robot.action_is_target()) {
    const Vec step = robot.rate_step_for(lc.control_period_s);
    lc.rate_step.assign(step.data(), step.data() + step.size());
  }
  VecF home_obs;
  robot.reset(0, home_obs);
  const Vec home = robot.target();
  for (int i = 0; i < 6; ++i) lc.home[std::size_t(i)] = home[i];
  lc.observe_measured = settings.robot_pose == QStringLiteral("measured");
  if (!settings.robot_profile.isEmpty()) {
    // The robot's own limits: its box, its step, its home and the speed of the move there.
    const auto profile = devices::link::RobotProfile::load(settings.robot_profile.toStdString());
    lc.workspace = profile.workspace;
    lc.max_step = profile.max_step;
    lc.home = profile.home;
    for (std::size_t i = 0; i < 6; ++i)
      lc.home_speed[i] = std::min(lc.home_speed[i], profile.max_speed[i]);
  }
  return lc;
}
#endif

}  // namespace

#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
// The scooping robot: simulated in this process, or a robot over the UDP link.
StudioFactory::TeacherSources StudioFactory::scoop_environment(const ui::SessionSettings& settings,
                                                               const std::string& action,
                                                               session::SessionParts& parts,
                                                               session::LoopConfig& loop,
                                                               EngineConfig& engine) {
  scoop::ScoopConfig robot_config;
  robot_config.action =
      action == "rate" ? scoop::ScoopActionMode::kRate : scoop::ScoopActionMode::kTarget;
  auto robot = std::make_unique<scoop::ScoopRobot>(robot_config);
  scoop_visual_state(settings, *robot, parts, loop, engine);
  if (settings.robot.isEmpty())
    return simulated_scoop(std::move(robot), std::uint64_t(settings.seed), parts);
  return linked_scoop(settings, *robot, parts);
}

StudioFactory::TeacherSources StudioFactory::simulated_scoop(
    std::unique_ptr<scoop::ScoopRobot> robot, std::uint64_t seed, session::SessionParts& parts) {
  const scoop::ScoopRobot* r = robot.get();
  TeacherSources sources;
  sources.max_rate_per_s = robot->max_rate_per_s();
  parts.scene_probe = [r](std::vector<double>& qpos) {
    scoop::PhysicsSnapshot snap;
    if (r->wait_snapshot(snap, -1, 0)) qpos = std::move(snap.qpos);
  };
  // The field expert with rate labels (docs/learning.md): with target-pose actions the
  // target one speed-limit step on, with rate actions that step as a rate. The simulated
  // operator aims at the field expert's goals (target poses) and drives the target itself.
  sources.make_expert = [r] {
    return scoop::make_scoop_expert(scoop::ScoopExpertKind::kField, *r, true);
  };
  sources.make_goal_expert = [r] { return std::make_unique<scoop::ReactiveScoopExpert>(*r, true); };
  // The simulated human anticipates its reaction delay on a model of the robot, as a person
  // does: labelling the state it saw, late, the field expert misses every ball (learning.md).
  sources.make_human_expert = [r](int lookahead) {
    return std::make_unique<scoop::AnticipatingScoopTeacher>(scoop::ScoopExpertKind::kField, *r,
                                                             true, lookahead);
  };
  // Its noise streams come from the session's seed, as in a scoop-study trial.
  sources.make_person = [r, seed] {
    teachers::PersonOptions p;
    p.seed = scoop::protocol_person_seed(seed, 0);
    return std::make_unique<PersonSessionTeacher>(std::make_unique<teachers::PersonTeacher>(*r, p));
  };
  scene_ = std::make_unique<Scene>();
  scene_->keep_alive = r->model();
  scene_->painter = make_scoop_painter(r->model().get());
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
  // The arena is the middle of a large floor: closer than the whole model.
  if (scene_fps_ > 0)
    scene_->renderer = std::make_unique<SceneRenderer>(r->model().get(), -1, 0.55, scene_fps_);
#endif
  parts.environment = std::move(robot);
  return sources;
}

StudioFactory::TeacherSources StudioFactory::linked_scoop(const ui::SessionSettings& settings,
                                                          scoop::ScoopRobot& robot,
                                                          session::SessionParts& parts) {
  scene_.reset();  // no scene view of a robot over the link
  TeacherSources sources;
  sources.max_rate_per_s = robot.max_rate_per_s();
  const LinkedRobotConfig lc = linked_robot_config(settings, robot);
  sources.make_expert = []() -> std::unique_ptr<Expert> {
    throw std::invalid_argument(
        "the scripted expert and the simulated human read the simulated robot's true state; "
        "teach a robot over the link with the SpaceMouse or the keyboard");
  };
  auto linked = std::make_unique<LinkedRobot>(lc);
  // The device panel's Robot row: what was sent last, how long ago, what the robot reports.
  parts.environment_status = [r = linked.get()] { return r->status(); };
  robot_home_ = [r = linked.get()] {
    r->request_home();
    return QStringLiteral("The robot moves to its home pose while the session holds");
  };
  // The robot's measured state, as the link reports it back: older than the link's hold
  // time, the loop holds ("robot state late") as the robot itself would without commands.
  // Before its first report the link itself holds until the robot answers.
  parts.robot_state_age_s = [r = linked.get()] {
    const auto report = r->report();
    if (!report) return -1.0;
    const auto now = std::chrono::steady_clock::now().time_since_epoch();
    return double(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count() -
                  report->received_ns) *
           1e-9;
  };
  parts.robot_state_max_age_s = devices::link::ReceiverLogic::Rule{}.hold_after_ms / 1000.0;
  parts.environment = std::move(linked);
  return sources;
}
#endif

// A simulated MuJoCo task (or the pendulum) with its scene view and its scripted expert.
StudioFactory::TeacherSources StudioFactory::simulated_task(const std::string& task,
                                                            session::SessionParts& parts) {
  TeacherSources sources;
#ifdef CUBEDAGGER_STUDIO_HAS_SIM
  parts.environment = sim::make_task(task);
  scene_.reset();
  if (task == "pendulum") {
    scene_ = std::make_unique<Scene>();
    scene_->painter = make_pendulum_painter();
  }
  if (auto* m = dynamic_cast<const sim::MujocoTask*>(parts.environment.get())) {
    parts.scene_probe = [m](std::vector<double>& qpos) {
      qpos.assign(m->data()->qpos, m->data()->qpos + m->model()->nq);
    };
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
    // Robots that run about are followed by the camera; the others are seen whole.
    const bool runs = task == "halfcheetah-headstand" || task == "hexaant";
    if (!scene_) scene_ = std::make_unique<Scene>();
    if (scene_fps_ > 0)
      scene_->renderer = std::make_unique<SceneRenderer>(m->model(), runs ? 1 : -1,
                                                         task == "pusher" ? 2.2 : 1.5, scene_fps_);
#endif
  }
  sources.make_expert = [task] { return sim::make_expert(task); };
#else
  (void)task;
  (void)parts;
  throw std::runtime_error(
      "this build of CubeDAgger Studio has no simulated tasks (MuJoCo was not found at build "
      "time)");
#endif
  return sources;
}

namespace {

#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
std::unique_ptr<session::Teacher> simulated_human(const ui::SessionSettings& settings,
                                                  const Environment& env,
                                                  const StudioFactory::TeacherSources& sources) {
  teachers::SimulatedHumanOptions human;
  human.control_period_s = env.control_period_s();
  // Lockstep: the human's clock is the loop's steps, as in scoop-study.
  if (settings.lockstep) human.clock = teachers::SimulatedHumanOptions::Clock::kManual;
  // The human's own reaction delay in control periods (the loop's nominal rate).
  std::shared_ptr<Expert> expert =
      sources.make_human_expert
          ? sources.make_human_expert(human.delay_in_periods(human.control_period_s))
          : sources.make_expert();
  return std::make_unique<SimulatedHumanTeacher>(expert, env.action_dim(), human);
}

// A simulated person at a spring-return puck: rate control on a pose-target robot, or the
// deflection itself on the scooping robot with rate actions.
std::unique_ptr<session::Teacher> simulated_operator(const std::string& task,
                                                     const Environment& env,
                                                     const StudioFactory::TeacherSources& sources) {
  const bool rate_robot = task == "scoop" && !env.action_is_target();
  if (!env.action_is_target() && !rate_robot)
    throw std::invalid_argument("the simulated operator drives a pose target by rate control; '" +
                                task + "' takes efforts: choose the simulated human");
  teachers::SimulatedOperatorOptions o;
  o.control_period_s = env.control_period_s();
  auto op = std::make_shared<teachers::SimulatedOperator>(
      sources.make_goal_expert ? sources.make_goal_expert() : sources.make_expert(),
      env.action_dim(), o);
  if (rate_robot) return std::make_unique<OperatorRateTeacher>(op, env.action_dim());
  auto rate = device_teacher(op, env, devices::SpaceMouseConfig{}.speed);
  auto& rt = static_cast<session::RateTeacher&>(*rate);
  rt.set_before_act([op](const VecF& obs, const Vec& target) { op->observe(obs, target); });
  rt.set_on_reset([op] { op->reset(); });
  return rate;
}

// The settings file the monitor tool and the settings screen use: axes, signs, scale, speed,
// dead zone and deadman. A malformed file stops here with the line and the fix.
std::shared_ptr<devices::SpaceMouse> open_spacemouse(devices::SpaceMouseConfig& config) {
  const std::string path = devices::default_spacemouse_config_path();
  std::string error;
  config = devices::load_spacemouse_config_or_defaults(path, &error);
  if (!error.empty()) throw std::runtime_error(error);
  return std::make_shared<devices::SpaceMouse>(config);
}
#endif

}  // namespace

std::unique_ptr<session::Teacher> StudioFactory::make_teacher(
    const ui::SessionSettings& settings, const std::string& task, const Environment& env,
    const TeacherSources& sources, std::shared_ptr<ui::KeyboardInput> keyboard) {
  const std::string teacher = settings.teacher.toStdString();
  std::unique_ptr<session::Teacher> made;
  if (teacher == "expert") {
    made = std::make_unique<session::SimulatedExpertTeacher>(sources.make_expert());
  } else if (teacher == "human") {
#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
    made = simulated_human(settings, env, sources);
#endif
  } else if (teacher == "operator") {
#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
    made = simulated_operator(task, env, sources);
#endif
  } else if (teacher == "spacemouse") {
#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
    devices::SpaceMouseConfig config;
    auto mouse = open_spacemouse(config);
    session_mouse_ = mouse;  // the settings screen's preview reads this one while it runs
    made = device_teacher(mouse, env, config.speed, sources.max_rate_per_s);
#endif
  } else if (teacher == "person") {
    if (!sources.make_person)
      throw std::invalid_argument(
          "the simulated person watches the simulated scooping robot: choose the task scoop "
          "without a robot over the link");
    made = sources.make_person();
  } else if (teacher == "keyboard") {
    if (!keyboard) throw std::runtime_error("the keyboard teacher needs the GUI window");
    made = device_teacher(keyboard, env, {0.5, 0.5, 0.5, 0.5, 0.5, 0.5});
  }
  if (!made) {
    throw std::invalid_argument("unknown teacher '" + teacher + "': choose one of " +
                                teachers().join(", ").toStdString());
  }
  return made;
}

std::unique_ptr<session::TeachingLoop> StudioFactory::create(
    const ui::SessionSettings& settings, std::shared_ptr<ui::KeyboardInput> keyboard) {
  EngineConfig engine = settings.engine_config();  // validates
  session::LoopConfig loop = settings.loop_config();
  const std::string task = settings.task.toStdString();
  // The scooping robot's action space: the session's, or for a resumed session the file's (one
  // recorded before the studio stored it was taught with the paper's target poses).
  std::string action = settings.action.toStdString();
  resume_note_.clear();
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  const std::string path = settings.record_path.toStdString();
  std::optional<RecordedSession> recorded;
  if (settings.resume && !path.empty()) {
    recorded = read_recorded_session(path);
    resume_note_ = resume_note(*recorded, task);
    action = recorded->action.empty() ? std::string("target") : recorded->action;
  }
#endif
  session::SessionParts parts;
  parts.task_name = task;
  TeacherSources sources;
  if (task == "scoop") {
#ifdef CUBEDAGGER_STUDIO_HAS_SCOOP
    sources = scoop_environment(settings, action, parts, loop, engine);
#else
    throw std::runtime_error(
        "this build has no scooping robot (it needs MuJoCo, EGL and OpenCV at build time)");
#endif
  } else {
    sources = simulated_task(task, parts);
  }
  parts.teacher = make_teacher(settings, task, *parts.environment, sources, std::move(keyboard));
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  if (settings.resume) {
    if (path.empty()) throw std::invalid_argument("resume needs the session file to continue");
    continue_recorded(*recorded, path, task, engine, loop);
  }
#endif
  auto result = std::make_unique<session::TeachingLoop>(std::move(parts), engine, loop);
  start_recording(*result, settings, task == "scoop" ? action : std::string());
  return result;
}

// The session's recording: the file it continues or starts, and its status in the device panel.
void StudioFactory::start_recording(session::TeachingLoop& loop,
                                    const ui::SessionSettings& settings,
                                    const std::string& action) {
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  const std::string path = settings.record_path.toStdString();
  record::FrameOptions frames;
  frames.every_steps = settings.record_frames;
  recording_ = std::make_shared<SessionRecording>(settings.task.toStdString(),
                                                  loop.engine().config(), action, frames);
  recording_->install(loop);
  if (!path.empty()) recording_->switch_to(path, settings.resume);
  resume_path_ = settings.resume ? path : std::string();
  loop.set_recording_status_source(
      [rec = recording_](double flush_timeout_s) { return rec->device_status(flush_timeout_s); });
#else
  (void)loop;
  (void)action;
  if (!settings.record_path.isEmpty())
    throw std::runtime_error(
        "this build cannot record sessions (SQLite was not found at build time)");
#endif
}

QString StudioFactory::prepare(session::TeachingLoop& loop) {
  earlier_ = {};
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  if (resume_path_.empty()) return {};
  // The dataset, the newest policy with its optimiser state and the episode counter come back
  // from the file before the first episode: read and made ready here, beside the loop, then
  // swapped into its engine between two ticks (the loop never waits for the file).
  const std::string path = resume_path_;
  record::ResumeData data;
  std::shared_ptr<Engine::PreparedPolicy> prepared;
  try {
    data = record::read_resume(path, loop.engine().state_dim(), loop.engine().action_dim());
    if (data.policy)
      prepared = std::make_shared<Engine::PreparedPolicy>(
          loop.engine().prepare_policy(std::move(*data.policy)));
  } catch (const record::SessionError&) {
    throw;
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot resume '" + path + "': " + e.what());
  }
  std::shared_ptr<Dataset> rows = std::move(data.dataset);
  const std::int64_t next_episode = data.result.next_episode;
  auto promise = std::make_shared<std::promise<std::string>>();
  std::future<std::string> done = promise->get_future();
  loop.run_when_training_idle(
      [rows, prepared, next_episode](Engine& e) {
        e.replace_dataset(*rows);
        if (prepared) e.install_policy(std::move(*prepared));
        e.set_episode(next_episode);
      },
      [promise](const std::string& error) { promise->set_value(error); });
  if (done.wait_for(std::chrono::seconds(120)) != std::future_status::ready)
    throw std::runtime_error("resuming '" + path + "' did not finish within 120 s");
  const std::string error = done.get();
  if (!error.empty()) throw std::runtime_error(error);
  earlier_ = earlier_results_of(path);
  std::string result = data.result.message;
  if (!resume_note_.empty()) result += (result.empty() ? "" : " ") + resume_note_;
  return QString::fromStdString(result);
#else
  (void)loop;
  return {};
#endif
}

bool StudioFactory::can_record() const {
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  return true;
#else
  return false;
#endif
}

void StudioFactory::set_recording(const QString& path) {
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  if (!recording_) throw std::runtime_error("no session: start one before recording");
  recording_->switch_to(path.toStdString());
#else
  (void)path;
  throw std::runtime_error(
      "this build cannot record sessions (SQLite was not found at build time)");
#endif
}

QString StudioFactory::recording_path() const {
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  return recording_ ? QString::fromStdString(recording_->path()) : QString();
#else
  return {};
#endif
}

QString StudioFactory::recording_problem() const {
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  if (!recording_) return {};
  const record::RecorderStatus st = recording_->status();
  return st.ok ? QString() : QString::fromStdString(st.message);
#else
  return {};
#endif
}

ui::SessionSettings StudioFactory::recorded_settings(const QString& path) {
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  const RecordedSession r = read_recorded_session(path.toStdString());
  ui::SessionSettings s;
  s.task = QString::fromStdString(r.task);
  s.method = QString::fromStdString(r.method);
  const EngineConfig& c = r.config;
  s.heads = c.policy.heads;
  QStringList hidden;
  for (int h : c.policy.hidden) hidden << QString::number(h);
  s.hidden = hidden.join(',');
  s.learning_rate = c.optimizer.lr;
  s.delta_bar = c.method.delta_bar;
  s.sigma_bar = c.method.sigma_bar;
  s.noise_time_constant_s = c.method.noise_time_constant_s;
  s.eps = c.eps;
  s.itp_budget = c.consensus.itp_budget;
  s.batch_size = c.batch_size;
  s.nll_beta = c.nll_beta;
  s.epochs_per_episode = c.epochs_per_episode;
  s.normalization = c.normalization;
  s.bias_correction = c.optimizer.bias_correction;
  // A file without the action space was recorded when the studio taught target poses only.
  s.action = r.action.empty() ? QStringLiteral("target") : QString::fromStdString(r.action);
  s.seed = int(r.seed);
  s.record_path = path;
  s.resume = true;
  return s;
#else
  (void)path;
  throw std::runtime_error("this build cannot read sessions (SQLite was not found at build time)");
#endif
}

QString StudioFactory::session_stopped(const session::TeachingLoop& loop) {
#ifdef CUBEDAGGER_STUDIO_HAS_RECORD
  if (!recording_) return {};
  const std::string problem = recording_->finish(loop);
  recording_.reset();
  return QString::fromStdString(problem);
#else
  (void)loop;
  return {};
#endif
}

QImage StudioFactory::render_scene(const session::Snapshot& snapshot, QSize size) {
  if (!scene_) return {};
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
  if (scene_->renderer && scene_->renderer->stats().error.empty()) {
    // Hand over the state and the size; the image comes back when the render thread is done.
    scene_->renderer->set_size(size);
    scene_->renderer->set_state(snapshot.scene);
    return scene_->renderer->take_image(&scene_->serial);
  }
#endif
  if (!scene_->painter) return {};
  return scene_->painter->paint(snapshot.scene, size);
}

QString StudioFactory::scene_status() const {
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
  if (scene_ && scene_->renderer) {
    const std::string error = scene_->renderer->stats().error;
    if (!error.empty())
      return QString::fromStdString(error) +
             (scene_->painter ? QStringLiteral(" (2-D view instead)") : QString());
  }
  if (scene_ && scene_->renderer) return {};
#endif
  if (!scene_ || !scene_->painter) return QStringLiteral("No scene view for this session");
  return {};
}

void StudioFactory::scene_mouse(int action, double dx, double dy) {
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
  if (!scene_ || !scene_->renderer) return;
  if (action < 0) {
    scene_->renderer->reset_camera();
    return;
  }
  scene_->renderer->move_camera(action == 0   ? SceneRenderer::Mouse::kRotate
                                : action == 1 ? SceneRenderer::Mouse::kMove
                                              : SceneRenderer::Mouse::kZoom,
                                dx, dy);
#else
  (void)action;
  (void)dx;
  (void)dy;
#endif
}

ui::SceneViewStats StudioFactory::scene_stats() const {
  ui::SceneViewStats out;
#ifdef CUBEDAGGER_STUDIO_HAS_SCENE3D
  if (scene_ && scene_->renderer) {
    const SceneRenderer::Stats st = scene_->renderer->stats();
    out.three_d = true;
    out.frames = st.frames;
    out.render_cpu_s = st.render_cpu_s;
    out.last_render_ms = st.last_render_ms;
    out.renderer = QString::fromStdString(st.gl_renderer);
    out.error = QString::fromStdString(st.error);
  }
#endif
  return out;
}

void StudioFactory::session_closed() {
  scene_.reset();
  robot_home_ = nullptr;
}

QString StudioFactory::robot_home() { return robot_home_ ? robot_home_() : QString(); }

bool StudioFactory::open_spacemouse_settings(QWidget* parent) {
#ifdef CUBEDAGGER_STUDIO_HAS_INPUT
  // libspnav keeps one connection per process: the preview reads the session's SpaceMouse while
  // one runs, else opens one for as long as the screen is open.
  std::shared_ptr<devices::SpaceMouse> mouse = session_mouse_.lock();
  const bool own = !mouse || !mouse->status().ok();
  if (own) {
    mouse = std::make_shared<devices::SpaceMouse>();
    mouse->start();
  }
  auto source = [mouse] {
    RawSpaceMouseInput in;
    const devices::InputState s = mouse->latest();
    in.connected = s.connected;
    in.buttons = s.buttons;
    in.raw = mouse->raw_axes();
    in.status = mouse->status();
    return in;
  };
  SpaceMouseDialog dialog(QString::fromStdString(devices::default_spacemouse_config_path()), source,
                          parent);
  // A running session's device takes the new shaping at once; its rate speed at the next session.
  QObject::connect(&dialog, &SpaceMouseDialog::saved,
                   [mouse](const devices::SpaceMouseConfig& c) { mouse->set_config(c); });
  dialog.exec();
  if (own) mouse->stop();
  return true;
#else
  (void)parent;
  return false;
#endif
}

}  // namespace cubedagger::studio
