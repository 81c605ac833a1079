// The study's statistics against values from independent implementations: R 4 (qnorm, pnorm,
// wilcox.test, p.adjust), which agree with scipy.stats (norm.isf, norm.sf, wilcoxon) and with
// the printed tables of the standard normal.

#include <gtest/gtest.h>

#include <vector>

#include "cubedagger/study/stats.hpp"

namespace cubedagger::study {
namespace {

TEST(StudyStats, NormalQuantileMatchesPublishedValues) {
  // qnorm(1 - q) in R, norm.isf(q) in scipy.
  EXPECT_NEAR(normal_upper_quantile(0.5), 0.0, 1e-15);
  EXPECT_NEAR(normal_upper_quantile(0.2), 0.8416212335729143, 1e-13);
  EXPECT_NEAR(normal_upper_quantile(0.05), 1.6448536269514722, 1e-13);
  EXPECT_NEAR(normal_upper_quantile(0.025), 1.959963984540054, 1e-13);
  EXPECT_NEAR(normal_upper_quantile(0.005), 2.5758293035489004, 1e-13);
  EXPECT_NEAR(normal_upper_quantile(0.001), 3.090232306167813, 1e-13);
  EXPECT_NEAR(normal_upper_quantile(1e-6), 4.753424308822899, 1e-12);
  EXPECT_NEAR(normal_upper_quantile(0.975), -1.959963984540054, 1e-13);
}

TEST(StudyStats, NormalTailMatchesPublishedValues) {
  // 1 - pnorm(z) in R, norm.sf(z) in scipy.
  EXPECT_NEAR(normal_sf(0.0), 0.5, 1e-16);
  EXPECT_NEAR(normal_sf(1.0), 0.15865525393145707, 1e-15);
  EXPECT_NEAR(normal_sf(1.959963984540054), 0.025, 1e-15);
  EXPECT_NEAR(normal_sf(3.0), 0.0013498980316300946, 1e-17);
  // The quantile inverts the tail.
  for (double q : {0.3, 0.01, 1e-4, 0.9})
    EXPECT_NEAR(normal_sf(normal_upper_quantile(q)), q, 1e-15);
}

TEST(StudyStats, SignedRankMatchesR) {
  // R's ?wilcox.test example (Hollander & Wolfe, p. 29, depression scale before and after):
  // wilcox.test(x, y, paired = TRUE, alternative = "greater") gives V = 40, p-value = 0.01953
  // (exact: 10 / 512), two-sided 0.03906 and "less" 0.9863 (505 / 512).
  const std::vector<double> x = {1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30};
  const std::vector<double> y = {0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29};
  std::vector<double> d(x.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = x[i] - y[i];
  EXPECT_NEAR(wilcoxon_signed_rank_p(d, +1), 10.0 / 512, 1e-15);
  EXPECT_NEAR(wilcoxon_signed_rank_p(d, 0), 20.0 / 512, 1e-15);
  EXPECT_NEAR(wilcoxon_signed_rank_p(d, -1), 505.0 / 512, 1e-15);
}

TEST(StudyStats, HolmMatchesRsPAdjust) {
  // p.adjust(c(0.01, 0.04, 0.03, 0.005), method = "holm") in R: 0.03 0.06 0.06 0.02.
  const std::vector<double> a = holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(a.size(), 4u);
  EXPECT_NEAR(a[0], 0.03, 1e-15);
  EXPECT_NEAR(a[1], 0.06, 1e-15);
  EXPECT_NEAR(a[2], 0.06, 1e-15);
  EXPECT_NEAR(a[3], 0.02, 1e-15);
}

}  // namespace
}  // namespace cubedagger::study
