#pragma once
// The camera frames a session keeps (session format 3): the newest camera frame every N steps,
// downscaled to a small size and JPEG-encoded (OpenCV's imencode), so that a replay shows what
// the robot saw. docs/sessions.md gives the cost per step (bench_record's BM_FrameEncode).

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace cubedagger::record {

struct FrameOptions {
  /// Keep a frame every this many steps; 0 keeps none.
  int every_steps = 0;
  /// The longer side of the stored image, pixels (the frame is scaled down to it, never up).
  int max_side_px = 160;
  int jpeg_quality = 75;  ///< 1..100 (OpenCV's IMWRITE_JPEG_QUALITY)
};

/// The options as stored in the session's meta table under kFrameOptionsKey (JSON), and back.
/// from_json throws SessionError(kCorrupt) naming the bad field.
inline constexpr const char* kFrameOptionsKey = "frames";
std::string frame_options_json(const FrameOptions& options);
FrameOptions frame_options_from_json(const std::string& json, const std::string& path);

/// Scale an 8-bit BGR (or grey) image down to `options.max_side_px` (INTER_AREA) and encode it as
/// JPEG into `jpeg` (its capacity is reused). `width` and `height` receive the encoded size.
/// Returns false for an empty or non-8-bit image.
bool encode_frame(const cv::Mat& image, const FrameOptions& options,
                  std::vector<std::uint8_t>& jpeg, int& width, int& height);

/// Decode a stored JPEG into an 8-bit BGR image. Throws SessionError(kCorrupt) naming `what`
/// (e.g. "the frame of step 3 of episode 1 in 's.cdsession'") when the bytes do not decode.
cv::Mat decode_frame(const std::vector<std::uint8_t>& jpeg, const std::string& what);

}  // namespace cubedagger::record
