// Dataset files (session/src/dataset_io.cpp, decode_dataset). The first byte chooses:
// odd, the rest is a whole file; even, the rest is a body wrapped in the magic and a valid CRC.

#include <cstring>

#include "cubedagger/serialization.hpp"
#include "cubedagger/session/dataset_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  std::vector<std::uint8_t> bytes;
  if (data[0] & 1) {
    bytes.assign(data + 1, data + size);
  } else {
    // magic, body, CRC-32 of the body
    const std::size_t body = size - 1;
    const std::uint32_t crc = cubedagger::crc32(data + 1, body);
    bytes.resize(8 + body + 4);
    std::memcpy(bytes.data(), "CDAGDAT1", 8);
    std::memcpy(bytes.data() + 8, data + 1, body);
    std::memcpy(bytes.data() + 8 + body, &crc, 4);
  }
  cubedagger::fuzz::expect_clean([&] {
    const cubedagger::session::DatasetRows rows =
        cubedagger::session::decode_dataset(bytes, "fuzz");
    cubedagger::Dataset d(rows.state_dim, rows.action_dim);
    cubedagger::session::append_rows(rows, d);
  });
  return 0;
}
