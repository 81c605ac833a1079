// `cubedagger scoop-study`: the paper's real-robot protocol on the simulated scooping robot.

#include <cstdio>

#include "args.hpp"
#include "commands.hpp"
#include "cubedagger/study/scoop_study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call

namespace {

// The protocol: what is taught by whom, how often the agent is tested alone.
void declare_protocol_options(ArgParser& p) {
  p.option("conditions", "LIST", "EV1, EV2, C1, C2, C3-white, C3, BC, DAgger, Agent",
           "EV1,C3-white,C3")
      .option("teachers", "LIST",
              "expert (scripted), human (simulated human), person (the simulated person of "
              "docs/person.md)",
              "expert")
      .option("expert", "KIND",
              "the scripted expert: field (a smooth function of the state), reactive (a "
              "function of the state with sharp switches) or phased (a phase machine)",
              "field")
      .option("expert-labels", "KIND",
              "rate: the current target moved toward the expert's goal at the robot's speed "
              "limits, as a person with a SpaceMouse gives it; goal: the expert's goal itself",
              "rate")
      .option("trials", "N", "trials per condition and teacher", "3")
      .option("episodes", "N", "teaching episodes per trial", "30")
      .option("steps", "N", "control steps per episode (30 Hz)", "1800")
      .option("test-every", "N", "test the agent alone after every N teaching episodes", "5")
      .option("final-tests", "N", "tests at the end of each trial", "5");
}

// The robot and its learning state: what the agent sees and what its action is.
void declare_robot_options(ArgParser& p, const ScoopStudyOptions& d) {
  p.option("state", "KIND",
           "visual (902-D), blind (visual, image features zeroed), privileged, visual-balls "
           "(visual and the balls' exact positions, a rung of the ladder)",
           "visual")
      .option("pose", "KIND",
              "pose in the state: measured (the torso's) or target (the commanded pose, the "
              "previous action; with --state privileged: the measured pose and the target)",
              "target")
      .option("action", "KIND",
              "what the agent's action is: target (the torso's target pose, the paper's) or "
              "rate (the target's rate: -1..1 moves it by up to the speed limits per step, as "
              "a SpaceMouse does; a departure)",
              d.action == scoop::ScoopActionMode::kRate ? "rate" : "target")
      .option("deploy", "KIND",
              "what the agent alone executes: rule (EnsembleDAgger's conditions the heads' "
              "mean, CubeDAgger's the consensus of the agent's candidates, the paper's) or mean "
              "(the heads' mean in every condition)",
              "rule")
      .option("ball-frame", "KIND",
              "with --state privileged: the balls' positions in the world or the net frame",
              "world")
      .option("balls", "LAYOUT",
              "where the balls start: around (the robot; the camera sees only the front ball "
              "from the home pose) or in-view (all three in the camera's view, the paper's)",
              "around")
      .option("camera", "WxH", "rendered frame size (the encoder pools to 128x128)",
              std::to_string(d.camera_width) + "x" + std::to_string(d.camera_height))
      .option("encoder", "SPEC",
              "image encoder of the visual states: builtin, builtin-spatial (builtin with where "
              "each hue is in the image, docs/vision.md) or an ONNX file",
              d.encoder);
}

// The network and the learning settings; their defaults are the "scoop-study" preset's.
void declare_learning_options(ArgParser& p, const ScoopStudyOptions& d) {
  std::string hidden_default;
  for (std::size_t i = 0; i < d.hidden.size(); ++i) {
    if (i > 0) hidden_default.push_back(',');
    hidden_default.append(std::to_string(d.hidden[i]));
  }
  p.option("hidden", "LIST", "hidden layer sizes", hidden_default)
      .option("heads", "K", "ensemble heads", std::to_string(d.heads))
      .option("lr", "X", "learning rate", fmt(d.lr))
      .option("optimizer", "NAME", "adaterm (the paper's) or adam", to_string(d.optimizer))
      .option("epochs", "N", "passes over the dataset after every episode (the paper: 1)",
              std::to_string(d.epochs_per_episode))
      .option("itp", "N", "ITP iteration budget of the consensus", std::to_string(d.itp_budget))
      .option("normalization", "KIND",
              "input normalisation: none (the paper's), first-epoch or every-epoch",
              to_string(d.normalization))
      .option("normalization-floor", "X", "smallest std the normalisation divides by",
              fmt(d.normalization_floor))
      .option("bias-correction", "KIND",
              "AdaTerm bias correction: adaptive (reference code's adabias_corr) or step (the "
              "paper's default)",
              to_string(d.bias_correction))
      .option("multiplier-lr", "X",
              "learning rate of the lambda and delta heads, x lr (the paper: 1)",
              fmt(d.multiplier_lr_scale))
      .option("nll-beta", "X",
              "beta of the beta-NLL, 0 to 1 (0: the paper's Gaussian NLL; 1: the means learn "
              "as with a squared error)",
              fmt(d.nll_beta))
      .option("sigma-bar", "X",
              "sigma_bar of every condition, in action units (the paper: 0.1, set for "
              "target-pose actions): EnsembleDAgger's uncertainty threshold; CubeDAgger's "
              "controlled uncertainty and the scale sigma_bar/3 of the expert's weight",
              fmt(d.sigma_bar));
}

// The teachers' models and the perturbed demonstrations.
void declare_teaching_options(ArgParser& p) {
  p.option("end-teaching-after", "N",
           "end a teaching episode N steps after all three balls counted (-1: never, the "
           "paper's)",
           "-1")
      .option("human-delay-ms", "MS", "the simulated human's reaction delay", "200")
      .option("human-noise", "X", "the simulated human's noise std (normalised units)", "0.05")
      .option("human-model", "KIND",
              "anticipating: the simulated human labels the state its answer will act on, "
              "predicted from its own last answers on a model of the robot (a person's forward "
              "model); late: it labels the state it saw, a reaction delay later",
              "anticipating")
      .option("teach-noise", "X",
              "perturbed demonstrations: std of a smooth deviation added to the executed action "
              "while teaching (labels stay the teacher's; 0: off, the paper's)",
              "0");
}

void read_protocol(const ArgParser& p, ScoopStudyOptions& o) {
  o.conditions = p.get_list("conditions");
  o.teachers = p.get_list("teachers");
  o.trials = int(p.get_int("trials", 1, 1000));
  o.episodes = int(p.get_int("episodes", 0, 100000));
  o.steps = int(p.get_int("steps", 1, 1000000));
  o.test_every = int(p.get_int("test-every", 0, 100000));
  o.final_tests = int(p.get_int("final-tests", 0, 1000));
}

void read_robot(const ArgParser& p, ScoopStudyOptions& o) {
  o.state = scoop_state_from_string(p.get("state"));
  o.measured_pose = p.get_choice("pose", {"measured", "target"}) == "measured";
  o.balls_in_net_frame = p.get_choice("ball-frame", {"world", "net"}) == "net";
  o.deploy_mean = p.get_choice("deploy", {"rule", "mean"}) == "mean";
  // The preset's settings unless given.
  if (p.given("action"))
    o.action = p.get_choice("action", {"target", "rate"}) == "rate"
                   ? scoop::ScoopActionMode::kRate
                   : scoop::ScoopActionMode::kTarget;
  const std::string cam = p.get("camera");
  const auto x = cam.find('x');
  long long w = 0, h = 0;
  if (x == std::string::npos || !parse_int(cam.substr(0, x), w) ||
      !parse_int(cam.substr(x + 1), h) || w < 16 || h < 16 || w > 4096 || h > 4096)
    throw UsageError("--camera must be WIDTHxHEIGHT, e.g. 160x120 or 640x480, not '" + cam + "'");
  o.camera_width = int(w);
  o.camera_height = int(h);
  o.encoder = p.get("encoder");
}

// The preset's settings unless given.
void read_learning(const ArgParser& p, ScoopStudyOptions& o) {
  if (p.given("hidden")) o.hidden.clear();
  for (const auto& s : p.given("hidden") ? p.get_list("hidden") : std::vector<std::string>{}) {
    long long v = 0;
    if (!parse_int(s, v) || v < 1 || v > 65536)
      throw UsageError("--hidden takes positive layer sizes, e.g. 512,256; not '" + s + "'");
    o.hidden.push_back(int(v));
  }
  if (p.given("heads")) o.heads = int(p.get_int("heads", 1, 100));
  if (p.given("lr")) o.lr = p.get_double("lr", 0, 1);
  if (p.given("itp")) o.itp_budget = int(p.get_int("itp", 1, 64));
  if (p.given("epochs")) o.epochs_per_episode = int(p.get_int("epochs", 1, 1000));
  try {
    if (p.given("normalization"))
      o.normalization = input_normalization_from_string(p.get("normalization"));
    if (p.given("bias-correction"))
      o.bias_correction = bias_correction_from_string(p.get("bias-correction"));
    o.expert = scoop::scoop_expert_from_string(p.get("expert"));
    if (p.given("optimizer")) o.optimizer = optimizer_from_string(p.get("optimizer"));
    o.balls = scoop::ball_layout_from_string(p.get("balls"));
    o.control_features = control_features_from_string(p.get("control-features"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (p.given("normalization-floor"))
    o.normalization_floor = p.get_double("normalization-floor", 1e-9, 1e9);
  if (p.given("multiplier-lr")) o.multiplier_lr_scale = p.get_double("multiplier-lr", 1e-9, 1e3);
  if (p.given("nll-beta")) o.nll_beta = p.get_double("nll-beta", 0, 1);
  if (p.given("sigma-bar")) o.sigma_bar = p.get_double("sigma-bar", 1e-6, 100);
}

void read_teaching(const ArgParser& p, ScoopStudyOptions& o) {
  o.end_teaching_after_done = int(p.get_int("end-teaching-after", -1, 1000000));
  o.human_delay_ms = p.get_double("human-delay-ms", 0, 10000);
  o.human_noise = p.get_double("human-noise", 0, 10);
  o.human_anticipates = p.get_choice("human-model", {"anticipating", "late"}) == "anticipating";
  o.teach_noise = p.get_double("teach-noise", 0, 10);
  o.seed = std::uint64_t(p.get_int("seed", 0, (1LL << 62)));
  o.jobs = int(p.get_int("jobs", 1, 2));
  o.test_untrained = p.flag_set("test-untrained");
  o.end_test_when_done = !p.flag_set("full-tests");
  o.progress = !p.flag_set("quiet");
  o.trace_tests = p.flag_set("trace-tests");
}

// The control tests' flag, the expert's labels, and the combinations that cannot run.
void read_tests_and_check(const ArgParser& p, ScoopStudyOptions& o) {
  o.blind_final_tests = p.flag_set("blind-final-tests");
  if (o.blind_final_tests && !has_image_features(o.state))
    throw UsageError(
        "--blind-final-tests needs --state visual or visual-balls (it zeroes the image "
        "features)");
  if (o.control_features != ScoopStudyOptions::ControlFeatures::kZero && !o.blind_final_tests)
    throw UsageError(
        "--control-features needs --blind-final-tests (it says what the control "
        "tests see)");
  o.expert_rate_limited = p.get_choice("expert-labels", {"rate", "goal"}) == "rate";
  if (o.action == scoop::ScoopActionMode::kRate && !o.expert_rate_limited)
    throw UsageError("--action rate needs --expert-labels rate (the goals are target poses)");
}

}  // namespace

int cmd_scoop_study(const Args& args) {
  return guarded("scoop-study", [&] {
    ArgParser p(
        "scoop-study",
        "The paper's real-robot protocol on the simulated scooping robot: per condition,\n"
        "teacher and trial, teaching episodes with the teacher, the agent tested alone every\n"
        "--test-every episodes and --final-tests times at the end, on seeds disjoint from the\n"
        "teaching seeds. Synchronous and seeded: the same build and CPU give the same numbers.\n"
        "Writes DIR/<condition>_<teacher>/trial_N/{episodes,tests}.csv as it goes, then\n"
        "DIR/summary.md, summary.csv and scoop_study.{png,svg}. Run it again to resume:\n"
        "finished trials are kept, an interrupted trial starts again. See docs/learning.md.");
    const ScoopStudyOptions d;  // the "scoop-study" preset's defaults
    p.option("out", "DIR", "output directory (created; resumed when it exists)", "", true)
        .option("preset", "NAME",
                "the learning settings the options below start from: scoop-study (their "
                "defaults: the paper's, with adaptive bias correction) or scoop-protocol (the "
                "protocol that teaches the robot: with --action rate --nll-beta 1 --epochs 10 "
                "--sigma-bar 1); options given explicitly win",
                "scoop-study");
    declare_protocol_options(p);
    declare_robot_options(p, d);
    declare_learning_options(p, d);
    declare_teaching_options(p);
    p.option("seed", "S", "seed of the trials", "0")
        .option("jobs", "N", "trials run side by side (at most 2 on a shared machine)", "1")
        .flag("test-untrained", "also test the untrained agent before the first episode")
        .flag("full-tests", "run every test for all its steps (no early end at three balls)")
        .flag("trace-tests",
              "write test_N_trace.csv per test: pose, action and the expert's label every 5th "
              "step")
        .flag("blind-final-tests",
              "with --state visual: repeat every final test on its seed with the image features "
              "zeroed (the control: a policy that still scoops replays a memorised path)")
        .option("control-features", "KIND",
                "with --blind-final-tests, what replaces the image features in the control "
                "tests: zero (in the state and the reservoir's input), mean (the policy's own "
                "training-set mean) or other-seed (the same step of the test before, on another "
                "seed); mean and other-seed stay in the features' range",
                "zero")
        .flag("report", "only rewrite the report of DIR")
        .flag("quiet", "no progress bar");
    if (!p.parse(args)) return 0;
    ScoopStudyOptions o;
    const std::string preset = p.get_choice("preset", {"scoop-study", "scoop-protocol"});
    o.apply_preset(learning_preset_from_string(preset));
    o.out = p.get("out");
    o.command = {"scoop-study"};
    o.command.insert(o.command.end(), args.begin(), args.end());
    if (p.flag_set("report")) {
      write_scoop_report(o.out);
      return 0;
    }
    read_protocol(p, o);
    read_robot(p, o);
    read_learning(p, o);
    read_teaching(p, o);
    read_tests_and_check(p, o);
    return run_scoop_study(o);
  });
}

}  // namespace cubedagger::cli
