#include "cubedagger/record/frame_codec.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record {

std::string frame_options_json(const FrameOptions& o) {
  return json_dump(Json{{"every_steps", o.every_steps},
                        {"max_side_px", o.max_side_px},
                        {"jpeg_quality", o.jpeg_quality},
                        {"codec", "jpeg"}});
}

FrameOptions frame_options_from_json(const std::string& text, const std::string& path) {
  FrameOptions o;
  try {
    const Json j = json_parse(text, "the frame options");
    o.every_steps = int(json_int(json_member(j, "every_steps"), "frames.every_steps"));
    o.max_side_px = int(json_int(json_member(j, "max_side_px"), "frames.max_side_px"));
    o.jpeg_quality = int(json_int(json_member(j, "jpeg_quality"), "frames.jpeg_quality"));
  } catch (const std::runtime_error& e) {
    throw SessionError(SessionErrorKind::kCorrupt,
                       "session file '" + path + "': its frame options are malformed (" + e.what() +
                           "). The file is damaged or was not written by CubeDAgger "
                           "Studio.");
  }
  return o;
}

bool encode_frame(const cv::Mat& image, const FrameOptions& options,
                  std::vector<std::uint8_t>& jpeg, int& width, int& height) {
  if (image.empty() || image.depth() != CV_8U) return false;
  const int longer = std::max(image.cols, image.rows);
  const int target = std::max(1, options.max_side_px);
  cv::Mat small;
  if (longer > target) {
    const double f = double(target) / double(longer);
    const cv::Size size(std::max(1, int(std::lround(image.cols * f))),
                        std::max(1, int(std::lround(image.rows * f))));
    cv::resize(image, small, size, 0, 0, cv::INTER_AREA);
  } else {
    small = image;
  }
  const int quality = std::clamp(options.jpeg_quality, 1, 100);
  if (!cv::imencode(".jpg", small, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality})) return false;
  width = small.cols;
  height = small.rows;
  return true;
}

cv::Mat decode_frame(const std::vector<std::uint8_t>& jpeg, const std::string& what) {
  cv::Mat image;
  if (!jpeg.empty()) {
    try {
      image = cv::imdecode(jpeg, cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      image.release();
    }
  }
  if (image.empty())
    throw SessionError(
        SessionErrorKind::kCorrupt,
        what + ": its " + std::to_string(jpeg.size()) +
            " bytes are not a JPEG image. The file is damaged; the steps are "
            "unaffected ('cubedagger inspect FILE --check' lists what else is damaged).");
  return image;
}

}  // namespace cubedagger::record
