#pragma once
// The robot link's shared secret: 32 random bytes in a file only its owner may read, the same
// file on the robot side and in the studio (docs/devices.md, "Key"). Every datagram carries a
// message authentication code made with it (libsodium's crypto_auth, HMAC-SHA-512-256).

#include <array>
#include <cstddef>
#include <string>

namespace cubedagger::devices::link {

constexpr std::size_t kKeySize = 32;  ///< bytes, crypto_auth_KEYBYTES

class LinkKey {
 public:
  /// The insecure key: 32 zero bytes that anyone knows. Datagrams carry a MAC as always, but it
  /// proves nothing; receivers use it only with --insecure, bound to the loopback.
  LinkKey();
  ~LinkKey();
  LinkKey(const LinkKey& other);
  LinkKey& operator=(const LinkKey& other);

  /// Reads a key file. Throws std::runtime_error naming the file, the problem and the fix when it
  /// is missing, not a regular file, readable or writable by group or others ("chmod 600 FILE"),
  /// or not exactly 32 bytes long ("make one with cubedagger-robot-receiver --make-key FILE").
  static LinkKey load(const std::string& path);
  /// Makes a new key file of 32 random bytes (libsodium's randombytes_buf) with mode 0600.
  /// Refuses to overwrite an existing file. Throws std::runtime_error naming the problem.
  static void make_file(const std::string& path);
  /// A key of the given bytes (tests and tools that hold the bytes already).
  static LinkKey from_bytes(const std::array<unsigned char, kKeySize>& bytes);

  bool insecure() const { return insecure_; }
  const unsigned char* data() const { return bytes_.data(); }
  /// Where the key came from: the file's path, or "insecure (no key file)".
  const std::string& origin() const { return origin_; }

 private:
  std::array<unsigned char, kKeySize> bytes_{};
  bool insecure_ = true;
  std::string origin_;
};

}  // namespace cubedagger::devices::link
