#include "studio_options.hpp"

#include <QCommandLineParser>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace cubedagger::studio {
namespace {

// A number option's value, in [lo, hi]; throws naming the option and the range.
double number(const QCommandLineParser& parser, const QString& name, double lo, double hi) {
  const QString text = parser.value(name);
  bool ok = false;
  const double v = text.toDouble(&ok);
  if (!ok || !(v >= lo && v <= hi)) {
    throw std::invalid_argument(QStringLiteral("--%1 %2: give a number between %3 and %4")
                                    .arg(name, text)
                                    .arg(lo)
                                    .arg(hi)
                                    .toStdString());
  }
  return v;
}

// The studio's options, one table for parsing and for --help.
void add_options(QCommandLineParser& parser) {
  parser.setApplicationDescription(
      QStringLiteral("CubeDAgger Studio: teach a robot or a simulated task interactively."));
  parser.setSingleDashWordOptionMode(QCommandLineParser::ParseAsLongOptions);
  const auto flag = [&](const QString& name, const QString& help) {
    parser.addOption(QCommandLineOption(name, help));
  };
  const auto value = [&](const QString& name, const QString& help, const QString& value_name) {
    parser.addOption(QCommandLineOption(name, help, value_name));
  };
  flag("offscreen", "run a whole session unattended (simulated expert), print a summary");
  flag("unattended", "the same on the current display (demos, screenshots under Xvfb)");
  flag("lockstep",
       "with --offscreen or --unattended: every step waits for its own camera frame, training "
       "runs to its end between episodes and the loop's steps are every clock; on the simulated "
       "scooping robot the session is a trial of cubedagger scoop-study with the same seed");
  value("task", "simulated task or robot (default: the last one used)", "NAME");
  value("method", "EV1 EV2 C1 C2 C3 or a baseline (BC DAgger HG-DAgger)", "NAME");
  value("teacher", "expert | human | operator | person | spacemouse | keyboard", "NAME");
  value("episodes", "unattended: teaching episodes (default 5)", "N");
  value("evaluate-every",
        "unattended: evaluate the agent alone after every N (default 5, 0 = never)", "N");
  value("rate", "control-loop rate (default 30; 0 = as fast as possible)", "HZ");
  value("steps", "steps per episode (default: the task's)", "N");
  value("heads", "ensemble size (default 10)", "K");
  value("hidden", "hidden layers (default 100,100; 512,256 on the scooping robot)", "A,B");
  value("action",
        "the scooping robot's action space: target (the target pose, the paper's) or rate (the "
        "target's rate, as a SpaceMouse drives it; a departure, the default on the scooping "
        "robot)",
        "SPACE");
  value("nll-beta",
        "beta of the beta-NLL: 0 is the paper's Gaussian NLL (default 1 on the scooping robot, a "
        "departure; 0 elsewhere)",
        "B");
  value("epochs",
        "passes over the dataset per episode: 1 is the paper's (default 10 on the scooping robot, "
        "a departure; 1 elsewhere)",
        "N");
  value("seed", "seed of the session", "N");
  value("measure", "run this long, then print GUI frame rate, loop jitter, GUI and process CPU",
        "SECONDS");
  value("screenshot", "write PNGs of the main window into DIR during the run", "DIR");
  value("screenshot-every", "seconds between screenshots (default 5)", "S");
  value("display-rate", "GUI redraw rate (default 60)", "HZ");
  value("scene-fps", "frame rate of the 3-D scene view at most (default 30; 0 = no 3-D view)",
        "HZ");
  value("timeout",
        "unattended runs fail after this long (default: four times the session's length at "
        "30 Hz, at least 1800)",
        "SECONDS");
  value("pause-wait",
        "unattended runs end (exit code 1) this long after a pause that needs an operator, a "
        "lost teacher or a protective stop (default 10)",
        "SECONDS");
  value("robot", "scooping robot over the UDP robot link at HOST:PORT (the real path)",
        "HOST:PORT");
  value("key-file", "the robot link's key file (the robot side's --key-file)", "FILE");
  value("pose",
        "the pose in the state of a robot over the link: commanded (the target sent, default) or "
        "measured (the pose the robot reports)",
        "SOURCE");
  value("profile",
        "the robot's profile file (workspace box, speed limits, largest step, home pose), the one "
        "its robot side enforces",
        "FILE");
  value("camera", "camera: device index (0), /dev/videoN, a video file or a stream URL", "SOURCE");
  value("encoder", "image encoder: builtin, builtin-spatial or the path of an ONNX file", "SPEC");
  value("record", "record every step into the session file FILE (see docs/sessions.md)", "FILE");
  value("record-frames",
        "with --record: keep the camera's frame every N steps, 160 px JPEG (default 1; 0 = none)",
        "N");
  value("replay", "open the recorded session FILE in the replay window", "FILE");
  value("seek", "with --replay: start at step N of the session's timeline (0 = its first)", "N");
  value("settings", "read and write settings in FILE instead of the user's", "FILE");
  parser.addHelpOption();
  parser.addVersionOption();
}

}  // namespace

QString usage() {
  QCommandLineParser parser;
  add_options(parser);
  // Read before any QCoreApplication exists: Qt cannot name the program then.
  return parser.helpText().replace(QStringLiteral("<executable_name>"),
                                   QStringLiteral("cubedagger-studio"));
}

bool has_qt_option(const QStringList& args) {
  static const QStringList qt = {"platform",        "platformpluginpath",
                                 "platformtheme",   "plugin",
                                 "qwindowgeometry", "qwindowicon",
                                 "qwindowtitle",    "reverse",
                                 "session",         "display",
                                 "geometry",        "style",
                                 "stylesheet",      "widgetcount",
                                 "qmljsdebugger",   "nograb",
                                 "dograb",          "sync"};
  for (const QString& a : args.mid(1)) {
    QString name = a;
    while (name.startsWith('-')) name.remove(0, 1);
    name = name.section('=', 0, 0);
    if (a.startsWith('-') && qt.contains(name)) return true;
  }
  return false;
}

StudioOptions parse_options(const QStringList& args) {
  QCommandLineParser parser;
  add_options(parser);
  if (!parser.parse(args)) {
    const QStringList unknown = parser.unknownOptionNames();
    if (!unknown.isEmpty()) {
      const QString name = unknown.first();
      throw std::invalid_argument(
          QStringLiteral("unknown option '%1%2': see cubedagger-studio --help")
              .arg(name.size() == 1 ? "-" : "--", name)
              .toStdString());
    }
    throw std::invalid_argument(
        (parser.errorText() + QStringLiteral(": see cubedagger-studio --help")).toStdString());
  }
  if (!parser.positionalArguments().isEmpty()) {
    throw std::invalid_argument(
        QStringLiteral("unexpected argument '%1': options start with -- (see --help)")
            .arg(parser.positionalArguments().first())
            .toStdString());
  }
  StudioOptions o;
  o.help = parser.isSet("help");
  o.version = parser.isSet("version");
  o.offscreen = parser.isSet("offscreen");
  o.unattended = parser.isSet("unattended");
  o.session.lockstep = parser.isSet("lockstep");
  if (o.session.lockstep && !o.offscreen && !o.unattended)
    throw std::invalid_argument(
        "--lockstep is for unattended sessions: give --offscreen or --unattended as well");
  auto text = [&](const char* name, QString& out, const char* field) {
    if (!parser.isSet(name)) return;
    out = parser.value(name);
    if (field) o.overridden << field;
  };
  auto num = [&](const char* name, auto& out, double lo, double hi, const char* field) {
    if (!parser.isSet(name)) return;
    out = static_cast<std::remove_reference_t<decltype(out)>>(number(parser, name, lo, hi));
    if (field) o.overridden << field;
  };
  text("task", o.session.task, "task");
  text("method", o.session.method, "method");
  text("teacher", o.session.teacher, "teacher");
  num("episodes", o.episodes, 1, 1e6, nullptr);
  num("evaluate-every", o.evaluate_every, 0, 1e6, nullptr);
  num("rate", o.session.rate_hz, 0, 2000, "rate_hz");
  num("steps", o.session.episode_steps, 1, 1e7, "episode_steps");
  num("heads", o.session.heads, 1, 64, "heads");
  text("hidden", o.session.hidden, "hidden");
  text("action", o.session.action, "action");
  num("nll-beta", o.session.nll_beta, 0, 1, "nll_beta");
  num("epochs", o.session.epochs_per_episode, 1, 1000, "epochs_per_episode");
  num("seed", o.session.seed, 0, 1e9, "seed");
  num("measure", o.measure_s, 1, 86400, nullptr);
  text("screenshot", o.screenshot_dir, nullptr);
  num("screenshot-every", o.screenshot_every_s, 0.1, 3600, nullptr);
  num("display-rate", o.display_hz, 1, 240, nullptr);
  num("timeout", o.timeout_s, 1, 1e6, nullptr);
  num("pause-wait", o.pause_wait_s, 0, 1e6, nullptr);
  num("scene-fps", o.scene_fps, 0, 240, nullptr);
  text("robot", o.session.robot, "robot");
  text("key-file", o.session.robot_key, "robot_key");
  text("pose", o.session.robot_pose, "robot_pose");
  text("profile", o.session.robot_profile, "robot_profile");
  text("camera", o.session.camera, "camera");
  text("encoder", o.session.encoder, "encoder");
  text("record", o.session.record_path, "record_path");
  num("record-frames", o.session.record_frames, 0, 1e6, "record_frames");
  text("replay", o.replay_file, nullptr);
  num("seek", o.replay_seek, 0, 9e15, nullptr);
  if (parser.isSet("seek") && o.replay_file.isEmpty())
    throw std::invalid_argument("--seek is for the replay: give --replay FILE as well");
  text("settings", o.settings_file, nullptr);
  return o;
}

ui::SessionSettings with_command_line(ui::SessionSettings s, const StudioOptions& o) {
  for (const QString& f : o.overridden) {
    if (f == "task") {
      s.task = o.session.task;
      s.apply_task_defaults();
    }
    if (f == "method") {
      s.method = o.session.method;
      try {
        s.apply_method_defaults();
      } catch (const std::exception&) {
        // Unknown method: start_session() names it and the known ones.
      }
    }
    if (f == "teacher") s.teacher = o.session.teacher;
    if (f == "rate_hz") s.rate_hz = o.session.rate_hz;
    if (f == "episode_steps") s.episode_steps = o.session.episode_steps;
    if (f == "heads") s.heads = o.session.heads;
    if (f == "hidden") s.hidden = o.session.hidden;
    if (f == "action") s.action = o.session.action;
    if (f == "nll_beta") s.nll_beta = o.session.nll_beta;
    if (f == "epochs_per_episode") s.epochs_per_episode = o.session.epochs_per_episode;
    if (f == "seed") s.seed = o.session.seed;
    if (f == "record_path") s.record_path = o.session.record_path;
    if (f == "record_frames") s.record_frames = o.session.record_frames;
    if (f == "robot") s.robot = o.session.robot;
    if (f == "robot_key") s.robot_key = o.session.robot_key;
    if (f == "robot_pose") s.robot_pose = o.session.robot_pose;
    if (f == "robot_profile") s.robot_profile = o.session.robot_profile;
    if (f == "camera") s.camera = o.session.camera;
    if (f == "encoder") s.encoder = o.session.encoder;
  }
  // sigma_bar is in the action's units: its default follows the action space.
  if (o.overridden.contains("action")) {
    try {
      s.sigma_bar = s.default_sigma_bar();
    } catch (const std::exception&) {
      // Unknown method: start_session() names it.
    }
  }
  return s;
}

}  // namespace cubedagger::studio
