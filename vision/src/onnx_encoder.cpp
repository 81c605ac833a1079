#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "cubedagger/vision/encoder.hpp"

namespace cubedagger::vision {

struct OnnxEncoder::Impl {
  std::string path;
  cv::dnn::Net net;
  cv::Mat rgb, rgb_f, blob;
};

namespace {

const char* const kExportHint =
    "export DINOv2 ViT-S/14 as described in docs/vision.md (input 1x3x518x518, output the "
    "384-entry CLS token), or use the built-in encoder ('builtin')";

[[noreturn]] void refuse(const std::string& path, const std::string& problem) {
  throw std::runtime_error("ONNX encoder '" + path + "': " + problem + "; fix: " + kExportHint);
}

// RGB in [0, 1], normalised with the ImageNet mean and standard deviation, as a 1x3xHxW blob.
void make_blob(const cv::Mat& input_bgr, cv::Mat& rgb, cv::Mat& rgb_f, cv::Mat& blob) {
  cv::cvtColor(input_bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb_f, CV_32FC3, 1.0 / 255.0);
  cv::subtract(rgb_f, cv::Scalar(0.485, 0.456, 0.406), rgb_f);
  cv::divide(rgb_f, cv::Scalar(0.229, 0.224, 0.225), rgb_f);
  blob = cv::dnn::blobFromImage(rgb_f);
}

}  // namespace

OnnxEncoder::OnnxEncoder(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) refuse(path, "the file does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) refuse(path, "this is not a regular file");
  if (std::filesystem::file_size(path, ec) == 0) refuse(path, "the file is empty");
  try {
    impl_->net = cv::dnn::readNetFromONNX(path);
  } catch (const cv::Exception& e) {
    refuse(path, std::string("OpenCV cannot read it as an ONNX model (") + e.what() + ")");
  }
  if (impl_->net.empty()) refuse(path, "OpenCV read an empty network from it");
  impl_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);

  // One forward pass on a blank (mean gray) frame checks the input and the output sizes.
  const cv::Mat blank(kEncoderInputSize, kEncoderInputSize, CV_8UC3, cv::Scalar(124, 116, 104));
  cv::Mat out;
  try {
    make_blob(blank, impl_->rgb, impl_->rgb_f, impl_->blob);
    impl_->net.setInput(impl_->blob);
    out = impl_->net.forward();
  } catch (const cv::Exception& e) {
    refuse(path, std::string("the model fails to run on a 1x3x518x518 input (") + e.what() + ")");
  }
  if (out.total() != std::size_t(kFeatureDim)) {
    std::string shape;
    for (int i = 0; i < out.dims; ++i) {
      if (i > 0) shape.push_back('x');
      shape.append(std::to_string(out.size[i]));
    }
    refuse(path, "the model outputs " + std::to_string(out.total()) + " values (shape " + shape +
                     "), expected " + std::to_string(kFeatureDim));
  }
}

OnnxEncoder::~OnnxEncoder() = default;

std::string OnnxEncoder::name() const { return "onnx:" + impl_->path; }

void OnnxEncoder::encode(const cv::Mat& frame_bgr, VecF& features) {
  const cv::Mat input = to_encoder_input(frame_bgr);
  make_blob(input, impl_->rgb, impl_->rgb_f, impl_->blob);
  impl_->net.setInput(impl_->blob);
  cv::Mat out = impl_->net.forward();
  if (out.total() != std::size_t(kFeatureDim) || out.depth() != CV_32F) {
    throw std::runtime_error("ONNX encoder '" + impl_->path + "': the output changed size to " +
                             std::to_string(out.total()) + " values");
  }
  features.resize(kFeatureDim);
  const float* src = out.ptr<float>();
  for (int i = 0; i < kFeatureDim; ++i) features[i] = src[i];
}

}  // namespace cubedagger::vision
