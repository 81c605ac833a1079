// Tests of core/src/serialization.cpp: bit-exact round trips and the refusal of bad files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include "cubedagger/optimizer.hpp"
#include "cubedagger/serialization.hpp"
#include "cubedagger/trainer.hpp"

namespace cubedagger {
namespace {

namespace fs = std::filesystem;

class PolicyFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cubedagger_serialization_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A trained policy with normalisation and optimiser state, so every field is non-trivial.
  static PolicyFile trained_file() {
    PolicyConfig c = PolicyConfig::simulation(5, 3);
    c.activation = Activation::kSilu;
    c.log_scale_min = -5.5f;
    PolicyFile f{EnsemblePolicy(c, 17), {}, "C3", 12};
    f.policy.set_input_normalization(VecF::LinSpaced(5, -1, 1), VecF::LinSpaced(5, 0.5f, 2));
    LossConfig lc;
    lc.controlled = true;
    PolicyTrainer t(f.policy, OptimizerConfig::adaterm(), lc);
    MatF s = MatF::Random(50, 5), a = MatF::Random(50, 3);
    for (int i = 0; i < 3; ++i) t.update(s, a);
    f.optimizer_state = t.optimizer().state();
    return f;
  }

  static std::string message_of(const std::string& path) {
    try {
      load_policy_file(path);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }

  static std::vector<std::uint8_t> read_bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  static void write_bytes(const fs::path& p, const std::vector<std::uint8_t>& b) {
    std::ofstream out(p, std::ios::binary);
    out.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
  }

  fs::path dir_;
};

TEST(Crc32, KnownValues) {
  const char* s = "123456789";
  EXPECT_EQ(crc32(s, 9), 0xCBF43926u);  // the IEEE check value
  EXPECT_EQ(crc32(s, 0), 0u);
  // Chaining over pieces equals one pass.
  EXPECT_EQ(crc32(s + 4, 5, crc32(s, 4)), 0xCBF43926u);
}

TEST_F(PolicyFileTest, RoundTripIsBitExact) {
  const PolicyFile f = trained_file();
  const std::string path = (dir_ / "policy.cdp").string();
  save_policy_file(path, f);
  const PolicyFile g = load_policy_file(path);
  EXPECT_TRUE(g.policy.same_parameters(f.policy));
  EXPECT_EQ(g.optimizer_state, f.optimizer_state);
  EXPECT_EQ(g.method, "C3");
  EXPECT_EQ(g.episodes, 12);
  EXPECT_EQ(g.policy.config().activation, Activation::kSilu);
  EXPECT_EQ(g.policy.config().log_scale_min, -5.5f);
  // Same outputs, bit for bit.
  VecF s = VecF::Random(5);
  PolicyOutput a, b;
  f.policy.act(s.data(), a);
  g.policy.act(s.data(), b);
  EXPECT_EQ(std::memcmp(a.mean.data(), b.mean.data(), sizeof(float) * std::size_t(a.mean.size())),
            0);
  EXPECT_EQ(
      std::memcmp(a.delta.data(), b.delta.data(), sizeof(float) * std::size_t(a.delta.size())), 0);
  // Encoding is deterministic and the file is exactly the encoding.
  EXPECT_EQ(encode_policy(g), encode_policy(f));
  EXPECT_EQ(read_bytes(path), encode_policy(f));
  // The restored optimiser state continues training.
  EnsemblePolicy p = g.policy;
  PolicyTrainer t(p, OptimizerConfig::adaterm(), LossConfig{});
  EXPECT_NO_THROW(t.optimizer().set_state(g.optimizer_state));
  EXPECT_EQ(t.optimizer().steps(), 3);
}

TEST_F(PolicyFileTest, RealRobotSizeRoundTrips) {
  PolicyFile f{EnsemblePolicy(PolicyConfig::real_robot(), 3), {}, "EV1", 0};
  const auto bytes = encode_policy(f);
  EXPECT_GT(bytes.size(), f.policy.parameter_count() * sizeof(float));
  const PolicyFile g = decode_policy(bytes, "memory");
  EXPECT_TRUE(g.policy.same_parameters(f.policy));
  EXPECT_TRUE(g.optimizer_state.empty());
}

TEST_F(PolicyFileTest, SaveReplacesAtomicallyAndLeavesNoTemporaryFiles) {
  const std::string path = (dir_ / "policy.cdp").string();
  PolicyFile f = trained_file();
  save_policy_file(path, f);
  f.episodes = 13;
  save_policy_file(path, f);
  EXPECT_EQ(load_policy_file(path).episodes, 13);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) {
    ++files;
    EXPECT_EQ(e.path().filename(), "policy.cdp");
  }
  EXPECT_EQ(files, 1);
}

TEST_F(PolicyFileTest, SaveIntoAMissingFolderNamesTheFile) {
  const std::string path = (dir_ / "no_such_folder" / "policy.cdp").string();
  try {
    save_policy_file(path, trained_file());
    FAIL() << "expected a refusal";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path), std::string::npos) << m;
    EXPECT_NE(m.find("does not exist. Create it"), std::string::npos) << m;
  }
}

TEST_F(PolicyFileTest, MissingFileIsRefused) {
  const std::string path = (dir_ / "absent.cdp").string();
  const std::string m = message_of(path);
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find("check the path"), std::string::npos) << m;
}

TEST_F(PolicyFileTest, NotAPolicyIsRefused) {
  const fs::path p = dir_ / "notes.txt";
  write_bytes(p, {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', '\n'});
  const std::string m = message_of(p.string());
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("not a CubeDAgger policy"), std::string::npos) << m;
  write_bytes(p, {});
  EXPECT_NE(message_of(p.string()).find("not a CubeDAgger policy"), std::string::npos);
}

TEST_F(PolicyFileTest, AnotherVersionIsRefused) {
  const fs::path p = dir_ / "future.cdp";
  auto bytes = encode_policy(trained_file());
  const std::uint32_t v = kPolicyFormatVersion + 1;
  std::memcpy(bytes.data() + 8, &v, 4);
  write_bytes(p, bytes);
  const std::string m = message_of(p.string());
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("version " + std::to_string(v)), std::string::npos) << m;
  EXPECT_NE(m.find("reads version " + std::to_string(kPolicyFormatVersion)), std::string::npos)
      << m;
}

TEST_F(PolicyFileTest, TruncatedFilesAreRefused) {
  const fs::path p = dir_ / "cut.cdp";
  const auto bytes = encode_policy(trained_file());
  for (std::size_t keep : {std::size_t(10), std::size_t(20), bytes.size() / 2, bytes.size() - 1}) {
    write_bytes(p, std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + std::ptrdiff_t(keep)));
    const std::string m = message_of(p.string());
    EXPECT_NE(m.find("truncated"), std::string::npos) << keep << ": " << m;
    EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  }
  auto longer = bytes;
  longer.push_back(0);
  write_bytes(p, longer);
  EXPECT_NE(message_of(p.string()).find("unexpected bytes"), std::string::npos);
}

TEST_F(PolicyFileTest, CorruptedBytesAreRefused) {
  const fs::path p = dir_ / "flip.cdp";
  const auto bytes = encode_policy(trained_file());
  // A flipped bit anywhere in the payload or the checksum.
  for (std::size_t at :
       {std::size_t(20), std::size_t(40), bytes.size() / 2, bytes.size() - 8, bytes.size() - 1}) {
    auto bad = bytes;
    bad[at] ^= 0x10;
    write_bytes(p, bad);
    const std::string m = message_of(p.string());
    EXPECT_NE(m.find("corrupted"), std::string::npos) << at << ": " << m;
    EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  }
}

// A payload whose checksum is right but whose contents do not fit together (a faulty writer):
// re-sign a modified payload so that only the structural checks can catch it.
TEST_F(PolicyFileTest, InconsistentSizesAreRefused) {
  const PolicyFile f = trained_file();
  auto bytes = encode_policy(f);
  const std::size_t header = 20;
  std::uint64_t payload_size;
  std::memcpy(&payload_size, bytes.data() + 12, 8);
  auto resign = [&](std::vector<std::uint8_t>& b) {
    std::uint64_t n;
    std::memcpy(&n, b.data() + 12, 8);
    const std::uint32_t c = crc32(b.data() + header, std::size_t(n));
    std::memcpy(b.data() + header + n, &c, 4);
  };
  // The state_dim field sits after the method string (u32 length + 2 bytes) and the episodes.
  const std::size_t state_dim_at = header + 4 + f.method.size() + 8;
  std::int32_t sd;
  std::memcpy(&sd, bytes.data() + state_dim_at, 4);
  ASSERT_EQ(sd, 5);
  auto bad = bytes;
  const std::int32_t wrong = 6;
  std::memcpy(bad.data() + state_dim_at, &wrong, 4);
  resign(bad);
  try {
    decode_policy(bad, "bad sizes");
    FAIL() << "expected a refusal";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'bad sizes'"), std::string::npos) << m;
    EXPECT_NE(m.find("corrupt"), std::string::npos) << m;
  }
  // A nonsense head count.
  bad = bytes;
  const std::int32_t zero = 0;
  std::memcpy(bad.data() + state_dim_at + 8, &zero, 4);
  resign(bad);
  EXPECT_THROW(decode_policy(bad, "zero heads"), std::runtime_error);
}

}  // namespace
}  // namespace cubedagger
