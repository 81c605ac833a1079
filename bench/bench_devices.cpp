// Per-frame costs of the real-robot visual state and of the simulated scooping robot.
//   BM_BuiltinEncoder    640x480 BGR frame -> 518x518 -> 384 features (built-in encoder)
//   BM_BuiltinSpatialEncoder   the same with the colour moments (builtin-spatial)
//   BM_OnnxEncoder/tiny  the same through OpenCV dnn with the tiny test model (conv + pool + Gemm)
//   BM_OnnxEncoder/user  the model in $CUBEDAGGER_ENCODER_ONNX (e.g. DINOv2 ViT-S/14), if set
//   BM_EchoState         one update of the 512-neuron reservoir with 390 inputs
//   BM_VisualState       encoder + reservoir: the whole 902-D state of one frame (built-in)
//   BM_CameraRender      one 640x480 frame of the scooping robot's camera (EGL, read-back, BGR);
//                        CPU is the whole process (llvmpipe renders on its own threads)
//   BM_ScoopStep         one 30 Hz control step of the scooping robot (3 ticks, 15 physics steps)
//   BM_ScoopStepWhileRendering  the same while the camera thread renders at 30 Hz
// Frames are rendered scenes of the scooping robot, so the encoders see realistic content.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "cubedagger/random.hpp"
#include "cubedagger/scoop/offscreen_renderer.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "cubedagger/vision/visual_state.hpp"

namespace {

using namespace cubedagger;

scoop::ScoopConfig scoop_config() {
  scoop::ScoopConfig c;
  c.model_path = std::string(CUBEDAGGER_RESOURCE_DIR) + "/models/scoop.xml";
  return c;
}

// A rendered camera frame (falls back to a synthetic one where EGL is missing).
const cv::Mat& test_frame() {
  static const cv::Mat frame = [] {
    try {
      scoop::ScoopRobot robot(scoop_config());
      VecF obs;
      robot.reset(1, obs);
      scoop::CameraRenderer renderer(robot.model(), 640, 480);
      scoop::PhysicsSnapshot snap;
      robot.wait_snapshot(snap, -1, 0);
      cv::Mat img;
      renderer.render(snap, img);
      return img;
    } catch (const std::exception&) {
      cv::Mat img(480, 640, CV_8UC3, cv::Scalar(120, 120, 120));
      cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(255));
      return img;
    }
  }();
  return frame;
}

void run_builtin(benchmark::State& state, vision::BuiltinEncoder::Variant variant) {
  test_frame();  // rendered once, outside the timing
  vision::BuiltinEncoder enc(variant);
  VecF f;
  for (auto _ : state) {
    enc.encode(test_frame(), f);
    benchmark::DoNotOptimize(f.data());
  }
}
void BM_BuiltinEncoder(benchmark::State& state) {
  run_builtin(state, vision::BuiltinEncoder::Variant::kPyramid);
}
BENCHMARK(BM_BuiltinEncoder)->Unit(benchmark::kMillisecond);
void BM_BuiltinSpatialEncoder(benchmark::State& state) {
  run_builtin(state, vision::BuiltinEncoder::Variant::kSpatial);
}
BENCHMARK(BM_BuiltinSpatialEncoder)->Unit(benchmark::kMillisecond);

void run_onnx(benchmark::State& state, const std::string& path) {
  if (path.empty() || !std::filesystem::exists(path)) {
    state.SkipWithError(("no ONNX model at '" + path + "'").c_str());
    return;
  }
  test_frame();
  std::unique_ptr<vision::OnnxEncoder> enc;
  try {
    enc = std::make_unique<vision::OnnxEncoder>(path);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  VecF f;
  for (auto _ : state) {
    enc->encode(test_frame(), f);
    benchmark::DoNotOptimize(f.data());
  }
}

void BM_OnnxEncoderTiny(benchmark::State& state) { run_onnx(state, CUBEDAGGER_TINY_ONNX); }
BENCHMARK(BM_OnnxEncoderTiny)->Name("BM_OnnxEncoder/tiny")->Unit(benchmark::kMillisecond);

void BM_OnnxEncoderUser(benchmark::State& state) {
  const char* p = std::getenv("CUBEDAGGER_ENCODER_ONNX");
  run_onnx(state, p ? p : "");
}
BENCHMARK(BM_OnnxEncoderUser)
    ->Name("BM_OnnxEncoder/user")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);

void BM_EchoState(benchmark::State& state) {
  vision::EchoStateNetwork esn;
  Rng rng(1);
  VecF u(390);
  for (int i = 0; i < 390; ++i) u[i] = float(rng.normal());
  for (auto _ : state) {
    benchmark::DoNotOptimize(esn.update(u).data());
  }
}
BENCHMARK(BM_EchoState)->Unit(benchmark::kMicrosecond);

void BM_VisualState(benchmark::State& state) {
  test_frame();
  vision::VisualStatePipeline pipe(std::make_unique<vision::BuiltinEncoder>());
  VecF pose = VecF::Zero(6), s;
  for (auto _ : state) {
    pipe.update(test_frame(), pose, s);
    benchmark::DoNotOptimize(s.data());
  }
}
BENCHMARK(BM_VisualState)->Unit(benchmark::kMillisecond);

void BM_CameraRender(benchmark::State& state) {
  std::string why;
  if (!scoop::OffscreenRenderer::egl_available(&why)) {
    state.SkipWithError(why.c_str());
    return;
  }
  scoop::ScoopRobot robot(scoop_config());
  VecF obs;
  robot.reset(1, obs);
  scoop::CameraRenderer renderer(robot.model(), 640, 480);
  scoop::PhysicsSnapshot snap;
  robot.wait_snapshot(snap, -1, 0);
  cv::Mat img;
  for (auto _ : state) {
    renderer.render(snap, img);
    benchmark::DoNotOptimize(img.data);
  }
  state.SetLabel(renderer.gl_renderer());
}
BENCHMARK(BM_CameraRender)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

void BM_ScoopStep(benchmark::State& state) {
  scoop::ScoopRobot robot(scoop_config());
  scoop::ScoopExpert expert(robot);
  VecF obs;
  Vec a;
  robot.reset(1, obs);
  expert.reset();
  for (auto _ : state) {
    expert.act(obs, a);
    robot.step(a, obs);
    if (robot.step_index() >= robot.episode_steps()) {
      robot.reset(1, obs);
      expert.reset();
    }
  }
}
BENCHMARK(BM_ScoopStep)->Unit(benchmark::kMicrosecond);

// The same with the onboard camera rendering every snapshot on its own thread: the control step
// only pays for the snapshot copy under the mutex (and for sharing the CPU).
void BM_ScoopStepWhileRendering(benchmark::State& state) {
  std::string why;
  if (!scoop::OffscreenRenderer::egl_available(&why)) {
    state.SkipWithError(why.c_str());
    return;
  }
  scoop::ScoopRobot robot(scoop_config());
  scoop::ScoopExpert expert(robot);
  VecF obs;
  Vec a;
  robot.reset(1, obs);
  expert.reset();
  scoop::SimCameraConfig cfg;
  cfg.max_fps = 30;
  scoop::SimCamera camera(robot, cfg);
  camera.start();
  for (auto _ : state) {
    expert.act(obs, a);
    robot.step(a, obs);
    if (robot.step_index() >= robot.episode_steps()) {
      robot.reset(1, obs);
      expert.reset();
    }
  }
  state.counters["frames"] = double(camera.frames_rendered());
  camera.stop();
}
BENCHMARK(BM_ScoopStepWhileRendering)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
