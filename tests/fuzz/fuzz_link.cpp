// The robot link's datagrams (devices/link): decode and the receiver's rule, fed a stream of
// datagrams cut from the input. Each datagram's first byte chooses whether its CRC is fixed up
// (so that the fuzzer gets past the checksum to the sequence logic) or left as it came.

#include <algorithm>
#include <cstring>

#include "cubedagger/devices/robot_link.hpp"
#include "fuzz_util.hpp"

using namespace cubedagger::devices::link;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ReceiverLogic receiver;
  std::int64_t now_ns = 0;
  std::size_t pos = 0;
  while (pos < size) {
    // Header byte: bit 0 = fix the CRC, bits 1..7 = length selector (full packet or short).
    const std::uint8_t head = data[pos++];
    std::size_t len =
        (head >> 1) == 0x7F ? (size - pos) : std::min<std::size_t>(kPacketSize, size - pos);
    if ((head >> 1) < 0x7F && (head >> 1) % 5 == 0) len = std::min<std::size_t>(len, head >> 3);
    std::vector<std::uint8_t> dgram(data + pos, data + pos + len);
    pos += len;
    if ((head & 1) && dgram.size() == kPacketSize) {
      const std::uint32_t crc = crc32(dgram.data(), kPacketSize - 4);
      std::memcpy(dgram.data() + kPacketSize - 4, &crc, 4);
    }
    TargetPacket packet;
    (void)decode(dgram.data(), dgram.size(), packet);
    std::int64_t skipped = 0;
    DecodeError error = DecodeError::kOk;
    now_ns += 33'000'000;
    (void)receiver.on_datagram(dgram.data(), dgram.size(), now_ns, packet, skipped, error);
    (void)receiver.update(now_ns);
  }
  return 0;
}
