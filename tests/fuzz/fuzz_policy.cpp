// Policy files (core/src/serialization.cpp, decode_policy). The first byte chooses: odd, the
// rest is a whole file as it is; even, the rest is a payload wrapped in a valid header and CRC,
// so that the fuzzer reaches the payload's parser past the checksum.

#include <cstring>

#include "cubedagger/serialization.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  std::vector<std::uint8_t> bytes;
  if (data[0] & 1) {
    bytes.assign(data + 1, data + size);
  } else {
    // magic, version, payload size, payload, CRC-32 of the payload
    const std::uint64_t payload = size - 1;
    const std::uint32_t version = cubedagger::kPolicyFormatVersion;
    const std::uint32_t crc = cubedagger::crc32(data + 1, payload);
    bytes.resize(20 + payload + 4);
    std::memcpy(bytes.data(), "CDAGPOL1", 8);
    std::memcpy(bytes.data() + 8, &version, 4);
    std::memcpy(bytes.data() + 12, &payload, 8);
    std::memcpy(bytes.data() + 20, data + 1, payload);
    std::memcpy(bytes.data() + 20 + payload, &crc, 4);
  }
  cubedagger::fuzz::expect_clean([&] {
    const cubedagger::PolicyFile f = cubedagger::decode_policy(bytes, "fuzz");
    // A policy that decodes must act without crashing.
    cubedagger::VecF s = cubedagger::VecF::Zero(f.policy.config().state_dim);
    cubedagger::PolicyOutput out;
    f.policy.act(s.data(), out);
  });
  return 0;
}
