#pragma once
// Hand-off primitives between the control loop and the threads beside it. Neither ever blocks the
// control loop: the latest-value mailbox swaps one pointer, the command queue is a bounded
// lock-free ring (Vyukov's multi-producer multi-consumer design).

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>

namespace cubedagger::session {

/// Keeps only the newest value. The writer publishes a new immutable value; readers take a
/// reference-counted pointer to whichever value is newest. Neither side waits for the other
/// beyond one atomic pointer exchange.
template <typename T>
class LatestValue {
 public:
  void publish(std::shared_ptr<const T> value) {
    value_.store(std::move(value), std::memory_order_release);
    version_.fetch_add(1, std::memory_order_acq_rel);
  }
  /// The newest value, or null before the first publish.
  std::shared_ptr<const T> latest() const { return value_.load(std::memory_order_acquire); }
  /// Increments on every publish (lets a reader skip work when nothing changed).
  std::uint64_t version() const { return version_.load(std::memory_order_acquire); }

 private:
  std::atomic<std::shared_ptr<const T>> value_;
  std::atomic<std::uint64_t> version_{0};
};

/// Bounded lock-free queue of trivially copyable values. push() fails (returns false) when full
/// rather than waiting; pop() returns nothing when empty. Capacity must be a power of two.
template <typename T, std::size_t Capacity>
class CommandQueue {
  static_assert((Capacity & (Capacity - 1)) == 0, "capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "commands must be trivially copyable");

 public:
  CommandQueue() {
    for (std::size_t i = 0; i < Capacity; ++i)
      cells_[i].sequence.store(i, std::memory_order_relaxed);
  }

  bool push(const T& value) {
    std::size_t pos = enqueue_.load(std::memory_order_relaxed);
    for (;;) {
      Cell& cell = cells_[pos & (Capacity - 1)];
      const std::size_t seq = cell.sequence.load(std::memory_order_acquire);
      const auto diff = static_cast<std::intptr_t>(seq) - static_cast<std::intptr_t>(pos);
      if (diff == 0) {
        if (enqueue_.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
          cell.value = value;
          cell.sequence.store(pos + 1, std::memory_order_release);
          return true;
        }
      } else if (diff < 0) {
        return false;  // full
      } else {
        pos = enqueue_.load(std::memory_order_relaxed);
      }
    }
  }

  std::optional<T> pop() {
    std::size_t pos = dequeue_.load(std::memory_order_relaxed);
    for (;;) {
      Cell& cell = cells_[pos & (Capacity - 1)];
      const std::size_t seq = cell.sequence.load(std::memory_order_acquire);
      const auto diff = static_cast<std::intptr_t>(seq) - static_cast<std::intptr_t>(pos + 1);
      if (diff == 0) {
        if (dequeue_.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
          T value = cell.value;
          cell.sequence.store(pos + Capacity, std::memory_order_release);
          return value;
        }
      } else if (diff < 0) {
        return std::nullopt;  // empty
      } else {
        pos = dequeue_.load(std::memory_order_relaxed);
      }
    }
  }

 private:
  struct Cell {
    std::atomic<std::size_t> sequence;
    T value{};
  };
  std::array<Cell, Capacity> cells_;
  alignas(64) std::atomic<std::size_t> enqueue_{0};
  alignas(64) std::atomic<std::size_t> dequeue_{0};
};

}  // namespace cubedagger::session
