// Tests of core/src/policy.cpp.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "cubedagger/policy.hpp"

// ---------------------------------------------------------------------------------------------
// Heap allocation counter for the whole core_tests binary. malloc is replaced here and forwards
// to the C library's; every allocation (std containers through operator new, Eigen's aligned
// malloc) goes through it. Other tests of this binary may use it through
//   extern "C" long cubedagger_test_malloc_count();
// counting begins at the first call to malloc.
namespace {
using MallocFn = void* (*)(std::size_t);
using FreeFn = void (*)(void*);
using CallocFn = void* (*)(std::size_t, std::size_t);
using ReallocFn = void* (*)(void*, std::size_t);
MallocFn real_malloc = nullptr;
FreeFn real_free = nullptr;
CallocFn real_calloc = nullptr;
ReallocFn real_realloc = nullptr;
std::atomic<long> g_malloc_count{0};
// dlsym itself may allocate before the real functions are known: serve that from a static arena.
alignas(64) char g_boot[16384];
std::size_t g_boot_used = 0;
bool g_resolving = false;

bool in_boot(void* p) {
  return p >= static_cast<void*>(g_boot) && p < static_cast<void*>(g_boot + sizeof(g_boot));
}
void* boot_alloc(std::size_t n) {
  const std::size_t a = (n + 63) & ~std::size_t(63);
  if (g_boot_used + a > sizeof(g_boot)) return nullptr;
  void* p = g_boot + g_boot_used;
  g_boot_used += a;
  return p;
}
void resolve() {
  if (real_malloc || g_resolving) return;
  g_resolving = true;
  real_free = reinterpret_cast<FreeFn>(dlsym(RTLD_NEXT, "free"));
  real_calloc = reinterpret_cast<CallocFn>(dlsym(RTLD_NEXT, "calloc"));
  real_realloc = reinterpret_cast<ReallocFn>(dlsym(RTLD_NEXT, "realloc"));
  real_malloc = reinterpret_cast<MallocFn>(dlsym(RTLD_NEXT, "malloc"));
  g_resolving = false;
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  resolve();
  if (!real_malloc) return boot_alloc(n);
  g_malloc_count.fetch_add(1, std::memory_order_relaxed);
  return real_malloc(n);
}
void free(void* p) {
  if (p == nullptr || in_boot(p)) return;
  resolve();
  real_free(p);
}
void* calloc(std::size_t n, std::size_t size) {
  resolve();
  if (!real_calloc) {
    void* p = boot_alloc(n * size);
    if (p) std::memset(p, 0, n * size);
    return p;
  }
  g_malloc_count.fetch_add(1, std::memory_order_relaxed);
  return real_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  resolve();
  g_malloc_count.fetch_add(1, std::memory_order_relaxed);
  if (in_boot(p)) {
    void* q = real_malloc(n);
    std::memcpy(
        q, p,
        std::min<std::size_t>(n, sizeof(g_boot) - std::size_t(static_cast<char*>(p) - g_boot)));
    return q;
  }
  return real_realloc(p, n);
}
long cubedagger_test_malloc_count() { return g_malloc_count.load(); }
}
// ---------------------------------------------------------------------------------------------

namespace cubedagger {
namespace {

TEST(PolicyConfig, PaperSizes) {
  const PolicyConfig sim = PolicyConfig::simulation(20, 7);
  EXPECT_EQ(sim.hidden, (std::vector<int>{100, 100}));
  EXPECT_EQ(sim.heads, 10);
  const PolicyConfig real = PolicyConfig::real_robot();
  EXPECT_EQ(real.state_dim, 902);
  EXPECT_EQ(real.action_dim, 6);
  EXPECT_EQ(real.hidden, (std::vector<int>{512, 256}));
}

TEST(PolicyConfig, InvalidConfigurationsAreRefusedWithTheField) {
  auto message = [](PolicyConfig c) {
    try {
      EnsemblePolicy p(c, 1);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  PolicyConfig c = PolicyConfig::simulation(4, 2);
  c.state_dim = 0;
  EXPECT_NE(message(c).find("state_dim"), std::string::npos);
  c = PolicyConfig::simulation(4, 2);
  c.action_dim = -1;
  EXPECT_NE(message(c).find("action_dim"), std::string::npos);
  c = PolicyConfig::simulation(4, 2);
  c.heads = 0;
  EXPECT_NE(message(c).find("heads"), std::string::npos);
  c = PolicyConfig::simulation(4, 2);
  c.hidden = {};
  EXPECT_NE(message(c).find("hidden"), std::string::npos);
  c = PolicyConfig::simulation(4, 2);
  c.hidden = {10, 0};
  EXPECT_NE(message(c).find("hidden layer 1"), std::string::npos);
  c = PolicyConfig::simulation(4, 2);
  c.log_scale_min = 3;
  EXPECT_NE(message(c).find("log_scale_min"), std::string::npos);
}

TEST(Activation, NamesRoundTripAndUnknownIsRefused) {
  for (Activation a : {Activation::kRelu, Activation::kTanh, Activation::kElu, Activation::kSilu})
    EXPECT_EQ(activation_from_string(to_string(a)), a);
  EXPECT_EQ(activation_from_string("ReLU"), Activation::kRelu);
  try {
    activation_from_string("sigmoid");
    FAIL() << "expected a refusal";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("relu, tanh, elu or silu"), std::string::npos);
  }
}

TEST(EnsemblePolicy, LayerShapesAndParameterCountAtBothPaperSizes) {
  struct Case {
    PolicyConfig c;
    std::size_t expected;
  };
  // sim: 20*100+100 + 100*100+100 + 100*140+140 + 2*(100*7+7)
  // real: 902*512+512 + 512*256+256 + 256*120+120 + 2*(256*6+6)
  const Case cases[] = {{PolicyConfig::simulation(20, 7), 2100 + 10100 + 14140 + 2 * 707},
                        {PolicyConfig::real_robot(), 462336 + 131328 + 30840 + 2 * 1542}};
  for (const Case& cs : cases) {
    EnsemblePolicy p(cs.c, 3);
    ASSERT_EQ(p.layers().size(), cs.c.hidden.size() + 3);
    EXPECT_EQ(p.parameter_count(), cs.expected);
    const auto& out = p.layers()[std::size_t(p.output_layer())];
    EXPECT_EQ(out.weight.rows(), 2 * cs.c.heads * cs.c.action_dim);
    EXPECT_EQ(p.layers()[std::size_t(p.lambda_layer())].weight.rows(), cs.c.action_dim);
    EXPECT_EQ(p.layers()[std::size_t(p.delta_layer())].weight.cols(), cs.c.hidden.back());
    VecF s = VecF::Random(cs.c.state_dim);
    PolicyOutput o;
    p.act(s.data(), o);
    EXPECT_EQ(o.mean.rows(), cs.c.heads);
    EXPECT_EQ(o.mean.cols(), cs.c.action_dim);
    EXPECT_TRUE(o.mean.allFinite());
    EXPECT_TRUE(o.log_scale.allFinite());
    EXPECT_TRUE(o.lambda.allFinite());
    EXPECT_TRUE(o.delta.allFinite());
  }
}

TEST(EnsemblePolicy, InitialisationIsDeterministicPerSeed) {
  const PolicyConfig c = PolicyConfig::simulation(6, 3);
  EnsemblePolicy a(c, 11), b(c, 11), d(c, 12);
  EXPECT_TRUE(a.same_parameters(b));
  EXPECT_FALSE(a.same_parameters(d));
  EXPECT_EQ(a.parameters(), b.parameters());
}

TEST(EnsemblePolicy, HeadsStartDifferentSoTheEnsembleIsDiverse) {
  const PolicyConfig c = PolicyConfig::simulation(6, 3);
  EnsemblePolicy p(c, 5);
  PolicyOutput o;
  for (int trial = 0; trial < 5; ++trial) {
    VecF s = VecF::Random(6);
    p.act(s.data(), o);
    for (int i = 0; i < 3; ++i) {
      const float mean = o.mean.col(i).mean();
      const float spread = std::sqrt((o.mean.col(i).array() - mean).square().mean());
      EXPECT_GT(spread, 0.05f) << "dimension " << i;
    }
    // No two heads identical.
    for (int k = 0; k < c.heads; ++k)
      for (int j = k + 1; j < c.heads; ++j)
        EXPECT_GT((o.mean.row(k) - o.mean.row(j)).norm(), 1e-3f);
  }
}

TEST(EnsemblePolicy, ForwardMatchesAHandComputation) {
  PolicyConfig c;
  c.state_dim = 2;
  c.action_dim = 1;
  c.heads = 2;
  c.hidden = {2};
  c.activation = Activation::kRelu;
  EnsemblePolicy p(c, 0);
  auto& L = p.layers();
  L[0].weight << 1, -1, 0.5f, 2;
  L[0].bias << 0.1f, -0.2f;
  // outputs: mean head 0, mean head 1, log scale head 0, log scale head 1
  L[1].weight << 1, 0, 0, 1, 0.5f, 0.5f, 10, 10;
  L[1].bias << 0, 1, -1, 0;
  L[2].weight << 2, -1;
  L[2].bias << 0.5f;
  L[3].weight << 0, 0;
  L[3].bias << 0;
  p.set_input_normalization((VecF(2) << 1, 0).finished(), (VecF(2) << 2, 1).finished());
  p.set_slack_domain(4.0f);
  const float s[2] = {2.0f, 1.0f};  // normalised: (2, 1)
  // h = relu([2 - 1 + 0.1, 1 + 2 - 0.2]) = [1.1, 2.8]
  PolicyOutput o;
  p.act(s, o);
  EXPECT_FLOAT_EQ(o.mean(0, 0), 1.1f);
  EXPECT_FLOAT_EQ(o.mean(1, 0), 3.8f);
  EXPECT_FLOAT_EQ(o.log_scale(0, 0), 0.5f * 1.1f + 0.5f * 2.8f - 1.0f);
  EXPECT_FLOAT_EQ(o.log_scale(1, 0), c.log_scale_max);  // 39 clamped
  EXPECT_FLOAT_EQ(o.lambda(0), 2 * 1.1f - 2.8f + 0.5f);
  EXPECT_FLOAT_EQ(o.delta(0), 2.0f);  // D sigmoid(0)
}

TEST(EnsemblePolicy, LogScaleIsClampedAndDeltaStaysInItsDomain) {
  const PolicyConfig c = PolicyConfig::simulation(4, 2);
  EnsemblePolicy p(c, 9);
  p.set_slack_domain(6.2f);
  auto& out = p.layers()[std::size_t(p.output_layer())];
  const int KA = c.heads * c.action_dim;
  out.bias.segment(KA, KA / 2).setConstant(100.0f);
  out.bias.segment(KA + KA / 2, KA / 2).setConstant(-100.0f);
  p.layers()[std::size_t(p.delta_layer())].bias << 50.0f, -50.0f;
  PolicyOutput o;
  VecF s = VecF::Random(4);
  p.act(s.data(), o);
  for (int k = 0; k < c.heads; ++k)
    for (int i = 0; i < c.action_dim; ++i) {
      const int j = k * c.action_dim + i;
      EXPECT_FLOAT_EQ(o.log_scale(k, i), j < KA / 2 ? c.log_scale_max : c.log_scale_min);
    }
  EXPECT_NEAR(o.delta(0), 6.2f, 1e-5f);
  EXPECT_NEAR(o.delta(1), 0.0f, 1e-5f);
  EXPECT_GE(o.delta(1), 0.0f);
}

TEST(EnsemblePolicy, NormalisationOfTheWrongSizeIsRefused) {
  EnsemblePolicy p(PolicyConfig::simulation(4, 2), 1);
  EXPECT_THROW(p.set_input_normalization(VecF::Zero(3), VecF::Ones(3)), std::invalid_argument);
  VecF bad = VecF::Ones(4);
  bad(2) = std::nanf("");
  EXPECT_THROW(p.set_input_normalization(VecF::Zero(4), bad), std::invalid_argument);
  EXPECT_THROW(p.set_parameters(VecF::Zero(5)), std::invalid_argument);
}

TEST(EnsemblePolicy, ParametersRoundTrip) {
  EnsemblePolicy p(PolicyConfig::simulation(4, 2), 1), q(PolicyConfig::simulation(4, 2), 2);
  q.set_parameters(p.parameters());
  EXPECT_TRUE(q.same_parameters(p));
}

TEST(EnsemblePolicy, ActDoesNotAllocateAfterTheFirstCall) {
  for (const PolicyConfig& c : {PolicyConfig::simulation(20, 7), PolicyConfig::real_robot()}) {
    for (Activation a :
         {Activation::kRelu, Activation::kTanh, Activation::kElu, Activation::kSilu}) {
      PolicyConfig cc = c;
      cc.activation = a;
      EnsemblePolicy p(cc, 4);
      VecF s = VecF::Random(cc.state_dim);
      PolicyOutput o;
      p.act(s.data(), o);  // sizes the buffers
      const long before = cubedagger_test_malloc_count();
      for (int i = 0; i < 20; ++i) {
        s(0) = float(i);
        p.act(s.data(), o);
      }
      EXPECT_EQ(cubedagger_test_malloc_count() - before, 0) << to_string(a);
    }
  }
  // The counter itself works.
  const long before = cubedagger_test_malloc_count();
  VecF v = VecF::Random(100);
  EXPECT_GT(cubedagger_test_malloc_count() - before, 0);
  EXPECT_TRUE(v.allFinite());
}

}  // namespace
}  // namespace cubedagger
