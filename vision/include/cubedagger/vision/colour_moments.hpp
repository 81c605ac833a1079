#pragma once
// Where each colour is in a frame: for every hue bin, the chroma-weighted mass of the pixels of
// that hue and their centroid and spread in the image. A generic, weight-free localisation cue
// (the spatial moments of per-hue maps, as a spatial soft-argmax reads keypoints off a
// convolutional map): it knows no scene, colour or object, only hue, chroma and pixel position.
// docs/vision.md, "Built-in spatial".

#include <opencv2/core.hpp>

namespace cubedagger::vision {

constexpr int kHueBins = 18;       ///< 20 degrees of hue each, centred at 10, 30, ... degrees
constexpr int kMomentsPerBin = 5;  ///< log mass, centroid x and y, spread x and y
constexpr int kColourMomentDim = kHueBins * kMomentsPerBin;

/// The colour moments of an 8-bit HSV image (OpenCV's hue 0..179) into `out[0..kColourMomentDim)`,
/// bin after bin: log10(mass + 1e-4) + 2, where mass is the bin's chroma^2-weighted share of the
/// pixels (-2 for an empty bin, 2 for a frame of one saturated hue); the centroid's x and y and
/// the spread's x and y, in units of half the image's width and height times 2 (the centroid in
/// [-2, 2], 0 at the centre and for an empty bin). Chroma is (max - min) / 255 of the pixel's
/// channels, so gray, white and black pixels weigh nothing; each pixel's hue is shared linearly
/// between the two nearest bin centres.
void colour_moments(const cv::Mat& hsv, float* out);

}  // namespace cubedagger::vision
