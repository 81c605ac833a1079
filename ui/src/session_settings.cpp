#include "cubedagger/ui/session_settings.hpp"

#include <stdexcept>

#include "cubedagger/names.hpp"

namespace cubedagger::ui {
namespace {
std::vector<int> parse_hidden(const QString& text) {
  std::vector<int> out;
  for (const QString& part : text.split(',', Qt::SkipEmptyParts)) {
    bool ok = false;
    const int n = part.trimmed().toInt(&ok);
    if (!ok || n < 1 || n > 4096) {
      throw std::invalid_argument("hidden layers '" + text.toStdString() +
                                  "': give comma-separated sizes between 1 and 4096, e.g. 100,100");
    }
    out.push_back(n);
  }
  if (out.empty())
    throw std::invalid_argument("hidden layers: give at least one size, e.g. 100,100");
  return out;
}
}  // namespace

QStringList method_names() {
  QStringList out;
  for (const auto& n : MethodConfig::names()) out << QString::fromStdString(n);
  return out;
}

LearningPreset SessionSettings::preset() const {
  return task == QStringLiteral("scoop") ? LearningPreset::kScoopProtocol
                                         : LearningPreset::kSimulationStudy;
}

void SessionSettings::apply_method_defaults() {
  const MethodConfig m = MethodConfig::by_name(method.toStdString());
  delta_bar = m.delta_bar;
  sigma_bar = default_sigma_bar();
  noise_time_constant_s = m.noise_time_constant_s;
}

double SessionSettings::default_sigma_bar() const {
  const std::string name = method.toStdString();
  const double papers = MethodConfig::by_name(name).sigma_bar;  // throws for an unknown method
  // The preset's sigma_bar is in units of its rate actions; with target poses, the paper's.
  const LearningSettings p = learning_preset(preset());
  if (p.rate_actions && action != QStringLiteral("rate")) return papers;
  return p.sigma_bar(name);
}

bool SessionSettings::sigma_bar_is_papers() const {
  try {
    return sigma_bar == MethodConfig::by_name(method.toStdString()).sigma_bar;
  } catch (const std::exception&) {
    return true;  // an unknown method: validate() names it
  }
}

void SessionSettings::apply_task_defaults() {
  const LearningSettings p = learning_preset(preset());
  heads = p.heads;
  QStringList sizes;
  for (int h : p.hidden) sizes << QString::number(h);
  hidden = sizes.join(',');
  learning_rate = p.optimizer.lr;
  itp_budget = p.itp_budget;
  eps = p.eps;
  batch_size = p.batch_size;
  apply_learning_defaults();
}

void SessionSettings::apply_learning_defaults() {
  const LearningSettings p = learning_preset(preset());
  action = p.rate_actions ? QStringLiteral("rate") : QStringLiteral("target");
  nll_beta = p.nll_beta;
  epochs_per_episode = p.epochs_per_episode;
  normalization.reset();
  bias_correction.reset();
  try {
    sigma_bar = default_sigma_bar();
  } catch (const std::exception&) {
    // An unknown method keeps its value: validate() names the method.
  }
}

QString SessionSettings::learning_summary(bool brief) const {
  // The brief form fits the status bar beside the loop's figures; the full one is its tooltip.
  EngineConfig c;
  c.method.name = method.toStdString();
  c.method.sigma_bar = sigma_bar;
  c.nll_beta = nll_beta;
  c.epochs_per_episode = epochs_per_episode;
  const LearningSettings p = learning_preset(preset());
  c.normalization = normalization.value_or(p.normalization);
  c.optimizer.bias_correction = bias_correction.value_or(p.optimizer.bias_correction);
  const bool rate = task == QStringLiteral("scoop") && !action_is_papers();
  QStringList departures;
  for (const Departure& d : paper_departures(c, rate))
    departures << QString::fromStdString(brief ? d.brief : d.text);
  if (departures.isEmpty()) return QStringLiteral("the paper's learning settings");
  if (brief) return QStringLiteral("departures: ") + departures.join(QStringLiteral(", "));
  return departures.join(QStringLiteral(", ")) + QStringLiteral(" (departures from the paper)");
}

void SessionSettings::validate() const {
  MethodConfig::by_name(method.toStdString());  // throws naming the known methods
  parse_hidden(hidden);
  auto range = [](const char* name, double v, double lo, double hi) {
    if (!(v >= lo && v <= hi)) {
      throw std::invalid_argument(std::string(name) + " = " + std::to_string(v) +
                                  " is out of range: use " + std::to_string(lo) + " .. " +
                                  std::to_string(hi));
    }
  };
  range("ensemble size K", heads, 1, 64);
  range("learning rate", learning_rate, 1e-7, 1.0);
  range("Delta_bar", delta_bar, 0, 10);
  range("sigma_bar", sigma_bar, 1e-6, 10);
  range("noise time constant T (s)", noise_time_constant_s, 0, 1000);
  range("eps", eps, 1e-9, 0.1);
  range("ITP budget", itp_budget, 1, 64);
  range("batch size", batch_size, 1, 100000);
  if (action != QStringLiteral("target") && action != QStringLiteral("rate"))
    throw std::invalid_argument("action space '" + action.toStdString() +
                                "': use target (the target pose, the paper's) or rate (the "
                                "target's rate, as a SpaceMouse drives it)");
  range("beta of the beta-NLL", nll_beta, 0, 1);
  range("passes over the dataset per episode", epochs_per_episode, 1, 1000);
  range("control rate (Hz)", rate_hz, 0, 2000);
  range("episode steps", episode_steps, 0, 10000000);
  if (!robot.isEmpty()) robot_address();
  if (robot_pose != QStringLiteral("commanded") && robot_pose != QStringLiteral("measured"))
    throw std::invalid_argument("pose '" + robot_pose.toStdString() +
                                "': choose commanded (the target sent) or measured (the pose the "
                                "robot reports)");
  if (encoder.trimmed().isEmpty())
    throw std::invalid_argument("encoder: give 'builtin' or the path of an ONNX file");
  range("camera frame age bound (ms; 0: automatic)", frame_age_bound_ms, 0, 60000);
  range("camera frame kept every N steps (0: none)", record_frames, 0, 1000000);
}

std::pair<QString, int> SessionSettings::robot_address() const {
  const QString host = robot.section(':', 0, -2).trimmed();
  bool ok = false;
  const int port = robot.section(':', -1).toInt(&ok);
  if (host.isEmpty() || !ok || port < 1 || port > 65535)
    throw std::invalid_argument("robot '" + robot.toStdString() +
                                "': give the robot's numeric address and UDP port as HOST:PORT, "
                                "e.g. 192.168.1.20:7700");
  return {host, port};
}

EngineConfig SessionSettings::engine_config() const {
  validate();
  EngineConfig c;
  c.method = MethodConfig::by_name(method.toStdString());
  c.method.delta_bar = delta_bar;
  c.method.sigma_bar = sigma_bar;
  c.method.noise_time_constant_s = noise_time_constant_s;
  c.policy.heads = heads;
  c.policy.hidden = parse_hidden(hidden);
  const LearningSettings preset_settings = learning_preset(preset());
  c.optimizer = preset_settings.optimizer;
  c.optimizer.lr = learning_rate;
  c.optimizer.bias_correction = bias_correction.value_or(preset_settings.optimizer.bias_correction);
  c.multiplier_lr_scale = preset_settings.multiplier_lr_scale;
  c.normalization = normalization.value_or(preset_settings.normalization);
  c.normalization_std_floor = preset_settings.normalization_std_floor;
  c.consensus.itp_budget = itp_budget;
  c.eps = eps;
  c.batch_size = batch_size;
  c.nll_beta = nll_beta;
  c.epochs_per_episode = epochs_per_episode;
  c.seed = std::uint64_t(seed);
  c.training = TrainingMode::kBackground;
  return c;
}

session::LoopConfig SessionSettings::loop_config() const {
  session::LoopConfig l;
  l.rate_hz = rate_hz;
  l.episode_steps = episode_steps;
  l.seed = std::uint64_t(seed);
  l.auto_episodes = auto_episodes;
  l.auto_evaluate_every = auto_evaluate_every;
  l.lockstep = lockstep;
  return l;
}

void SessionSettings::save(QSettings& s) const {
  s.beginGroup("session");
  s.setValue("task", task);
  s.setValue("method", method);
  s.setValue("teacher", teacher);
  s.setValue("heads", heads);
  s.setValue("hidden", hidden);
  s.setValue("learning_rate", learning_rate);
  s.setValue("delta_bar", delta_bar);
  s.setValue("sigma_bar", sigma_bar);
  s.setValue("noise_time_constant_s", noise_time_constant_s);
  s.setValue("eps", eps);
  s.setValue("itp_budget", itp_budget);
  s.setValue("batch_size", batch_size);
  s.setValue("action", action);
  s.setValue("nll_beta", nll_beta);
  s.setValue("epochs_per_episode", epochs_per_episode);
  // Stored only when they are not the task's preset (a resumed session's own).
  if (normalization)
    s.setValue("normalization", QString(to_string(*normalization)));
  else
    s.remove("normalization");
  if (bias_correction)
    s.setValue("bias_correction", QString(to_string(*bias_correction)));
  else
    s.remove("bias_correction");
  s.setValue("seed", seed);
  s.setValue("rate_hz", rate_hz);
  s.setValue("episode_steps", episode_steps);
  s.setValue("robot", robot);
  s.setValue("robot_key", robot_key);
  s.setValue("robot_pose", robot_pose);
  s.setValue("robot_profile", robot_profile);
  s.setValue("camera", camera);
  s.setValue("encoder", encoder);
  s.setValue("frame_age_bound_ms", frame_age_bound_ms);
  s.setValue("record_frames", record_frames);
  s.endGroup();
}

SessionSettings SessionSettings::load(QSettings& s) {
  SessionSettings d;
  s.beginGroup("session");
  d.task = s.value("task", d.task).toString();
  d.method = s.value("method", d.method).toString();
  d.teacher = s.value("teacher", d.teacher).toString();
  d.heads = s.value("heads", d.heads).toInt();
  d.hidden = s.value("hidden", d.hidden).toString();
  d.learning_rate = s.value("learning_rate", d.learning_rate).toDouble();
  d.delta_bar = s.value("delta_bar", d.delta_bar).toDouble();
  d.sigma_bar = s.value("sigma_bar", d.sigma_bar).toDouble();
  d.noise_time_constant_s = s.value("noise_time_constant_s", d.noise_time_constant_s).toDouble();
  d.eps = s.value("eps", d.eps).toDouble();
  d.itp_budget = s.value("itp_budget", d.itp_budget).toInt();
  d.batch_size = s.value("batch_size", d.batch_size).toInt();
  // Settings saved before these three existed take the task's defaults for them.
  SessionSettings learning;
  learning.task = d.task;
  learning.apply_learning_defaults();
  d.action = s.value("action", learning.action).toString();
  d.nll_beta = s.value("nll_beta", learning.nll_beta).toDouble();
  d.epochs_per_episode = s.value("epochs_per_episode", learning.epochs_per_episode).toInt();
  if (s.contains("normalization"))
    d.normalization =
        enum_from_name<InputNormalization>(s.value("normalization").toString().toStdString());
  if (s.contains("bias_correction"))
    d.bias_correction =
        enum_from_name<BiasCorrection>(s.value("bias_correction").toString().toStdString());
  d.seed = s.value("seed", d.seed).toInt();
  d.rate_hz = s.value("rate_hz", d.rate_hz).toDouble();
  d.episode_steps = s.value("episode_steps", d.episode_steps).toInt();
  d.robot = s.value("robot", d.robot).toString();
  d.robot_key = s.value("robot_key", d.robot_key).toString();
  d.robot_pose = s.value("robot_pose", d.robot_pose).toString();
  d.robot_profile = s.value("robot_profile", d.robot_profile).toString();
  d.camera = s.value("camera", d.camera).toString();
  d.encoder = s.value("encoder", d.encoder).toString();
  d.frame_age_bound_ms = s.value("frame_age_bound_ms", d.frame_age_bound_ms).toDouble();
  d.record_frames = s.value("record_frames", d.record_frames).toInt();
  s.endGroup();
  // A stored value the program no longer accepts falls back to the defaults instead of
  // refusing to start.
  try {
    d.validate();
  } catch (const std::exception&) {
    d = SessionSettings{};
  }
  return d;
}

}  // namespace cubedagger::ui
