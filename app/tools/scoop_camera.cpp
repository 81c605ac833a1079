// cubedagger-scoop-camera: render the scooping robot's onboard camera headless.
//   cubedagger-scoop-camera [--seed N] [--steps N] [--out FILE.png] [--balls LAYOUT] [--expert]
// Resets the robot with the seed, runs N steps (the scripted expert with --expert, else holding
// the home pose), writes the last frame as a PNG, and prints the mean render time per frame.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "cubedagger/options/options.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/sim_camera.hpp"

using namespace cubedagger;

int main(int argc, char** argv) {
  options::ArgParser p(
      "cubedagger-scoop-camera",
      "Renders the scooping robot's onboard camera headless: resets the robot with\n"
      "the seed, runs the steps (the scripted expert with --expert, else holding\n"
      "the home pose), writes the last frame as a PNG and prints the mean render\n"
      "time per frame.");
  p.option("seed", "N", "reset seed", "0")
      .option("steps", "N", "control steps before the frame is written", "0")
      .option("out", "FILE.png", "the image to write", "scoop_camera.png")
      .option("balls", "LAYOUT", "where the balls start: around or in-view", "around")
      .flag("expert", "drive with the scripted expert");
  return options::run_main(p, argc, argv, [&] {
    const auto seed = std::uint64_t(p.get_int("seed", 0, std::numeric_limits<long long>::max()));
    const int steps = int(p.get_int("steps", 0, 10000000));
    const std::string out = p.get("out");
    const bool expert = p.flag_set("expert");
    try {
      scoop::ScoopConfig robot_cfg;
      try {
        robot_cfg.balls = scoop::ball_layout_from_string(p.get("balls"));
      } catch (const std::invalid_argument& e) {
        throw options::UsageError(std::string("--balls: ") + e.what());
      }
      scoop::ScoopRobot robot(robot_cfg);
      scoop::ScoopExpert scripted(robot);
      VecF obs;
      robot.reset(seed, obs);
      scripted.reset();
      scoop::SimCameraConfig cfg;
      cfg.max_fps = 0;
      scoop::SimCamera camera(robot, cfg);
      camera.start();
      devices::Frame frame;
      Vec action = Vec::Zero(6);
      action = robot.to_normalised(robot.target());
      for (int t = 0; t < steps; ++t) {
        if (expert) scripted.act(obs, action);
        robot.step(action, obs);
        // Throttle to the renderer so that every step is rendered (measures the render cost).
        if (!camera.wait_frame(robot.snapshot_sequence(), frame, 10000)) break;
      }
      if (!camera.wait_frame(robot.snapshot_sequence(), frame, 10000)) {
        std::fprintf(stderr, "error: no frame: %s\n", camera.status().message.c_str());
        return 1;
      }
      cv::imwrite(out, frame.image);
      std::printf(
          "renderer: %s\nframes rendered: %lld\nmean render time: %.2f ms per %dx%d frame\n"
          "score: %d\nwrote %s\n",
          camera.gl_renderer().c_str(), static_cast<long long>(camera.frames_rendered()),
          camera.mean_render_ms(), frame.image.cols, frame.image.rows, robot.score(), out.c_str());
      camera.stop();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
    return 0;
  });
}
