// The plotting layer renders what it is told to: text, dashes, fills, in both formats (Cairo).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "cubedagger/study/plot.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study::plot {
namespace {

namespace fs = std::filesystem;

fs::path temp_base(const std::string& name) {
  return fs::temp_directory_path() / ("cubedagger-plot-" + std::to_string(::getpid()) + "-" + name);
}

int dark_pixels(const cv::Mat& img, cv::Rect r) {
  int n = 0;
  const cv::Mat roi = img(r);
  for (int y = 0; y < roi.rows; ++y) {
    for (int x = 0; x < roi.cols; ++x) {
      const auto p = roi.at<cv::Vec3b>(y, x);
      if (p[0] < 128 && p[1] < 128 && p[2] < 128) ++n;
    }
  }
  return n;
}

TEST(CliPlot, TicksAreNiceAndCoverTheRange) {
  const auto u = nice_ticks(0, 1, 5);
  ASSERT_EQ(u.size(), 6u);
  EXPECT_DOUBLE_EQ(u.front(), 0.0);
  EXPECT_NEAR(u.back(), 1.0, 1e-12);
  EXPECT_NEAR(u[1], 0.2, 1e-12);
  const auto t = nice_ticks(-37, 112, 5);
  ASSERT_GE(t.size(), 3u);
  EXPECT_LE(t.front(), -37 + 50);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 50);
  EXPECT_TRUE(nice_ticks(1, 1).empty());
  EXPECT_EQ(tick_label(0.5, 0.25), "0.50");
  EXPECT_EQ(tick_label(20, 10), "20");
  EXPECT_EQ(tick_label(-0.0, 0.1), "0.0");
}

TEST(CliPlot, RastersTextDashesAndFills) {
  Figure fig(300, 120);
  fig.text(10, 30, "Score", 20, hex(0x000000));
  fig.line(10, 80, 290, 80, {hex(0x000000), 2.0, true});
  fig.fill_rect(200, 10, 60, 40, hex(0x0000ff), 0.5);
  const fs::path base = temp_base("raster");
  fig.save(base);
  const cv::Mat img = cv::imread(base.string() + ".png", cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 300);
  ASSERT_EQ(img.rows, 120);
  EXPECT_GT(dark_pixels(img, {10, 10, 80, 25}), 40);  // the word is there
  EXPECT_EQ(dark_pixels(img, {10, 40, 150, 30}), 0);  // nothing below it
  // The dashed line alternates ink and gaps along its length.
  int runs = 0;
  bool ink = false;
  for (int x = 10; x < 290; ++x) {
    const bool now = img.at<cv::Vec3b>(80, x)[0] < 128;
    if (now && !ink) ++runs;
    ink = now;
  }
  EXPECT_GE(runs, 13);  // 280 px of 12 px dashes and 8 px gaps
  EXPECT_LE(runs, 15);
  // Half-transparent blue over white.
  const auto p = img.at<cv::Vec3b>(30, 230);
  EXPECT_GT(p[0], 240);
  EXPECT_NEAR(p[2], 128, 10);
  const std::string svg = read_text(base.string() + ".svg");
  // The same drawing: the word as its five glyphs, the dashes, the transparent fill.
  std::size_t glyphs = 0;
  for (std::size_t at = svg.find("<use xlink:href=\"#glyph"); at != std::string::npos;
       at = svg.find("<use xlink:href=\"#glyph", at + 1))
    ++glyphs;
  EXPECT_EQ(glyphs, 5u) << svg;
  EXPECT_NE(svg.find("stroke-dasharray:12,8;"), std::string::npos) << svg;
  EXPECT_NE(svg.find("fill-opacity:0.5;"), std::string::npos) << svg;
  EXPECT_NE(svg.find("width=\"300px\" height=\"120px\""), std::string::npos) << svg;
  fs::remove(base.string() + ".png");
  fs::remove(base.string() + ".svg");
}

TEST(CliPlot, VerticalTextRunsUpwards) {
  Figure fig(100, 200);
  fig.text(50, 100, "Robustness", 16, hex(0x000000), HAlign::kCenter, VAlign::kMiddle, true);
  const fs::path base = temp_base("vertical");
  fig.save_png(base.string() + ".png");
  const cv::Mat img = cv::imread(base.string() + ".png", cv::IMREAD_COLOR);
  EXPECT_GT(dark_pixels(img, {40, 40, 20, 120}), 60);
  EXPECT_EQ(dark_pixels(img, {0, 0, 30, 200}), 0);  // not drawn horizontally
  fs::remove(base.string() + ".png");
}

}  // namespace
}  // namespace cubedagger::study::plot
