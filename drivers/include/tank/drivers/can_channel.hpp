// One raw AF_CAN socket on one interface, as both of the project's CAN nodes
// use it: tankd's SocketCAN driver and tank-plant. It opens the socket
// (non-blocking, kernel filters for the RX IDs in any frame format, optional
// error frames, sized buffers), drains it without blocking up to a bound,
// sends without blocking, notices a lost interface and reattaches every
// reattach interval. Frames cross it as protocol CanFrames; from_kernel and
// to_kernel are the only conversions to the kernel's structs.
//
// Real time: after open(), drain/send/maybe_reattach never allocate
// and never block (reopening a lost interface is a few syscalls, once per
// reattach interval); interface_up() reads sysfs and is for start-up only.
#pragma once

#include <linux/can.h>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <type_traits>

#include "tank/drivers/can_protocol.hpp"
#include "tank/sys/fd.hpp"

namespace tank::drivers::can {

// A received kernel frame (CAN_MTU or CANFD_MTU bytes) as a CanFrame.
CanFrame from_kernel(const canfd_frame& k, bool fd) noexcept;
// A classic frame for the kernel: id with CAN_EFF_FLAG/CAN_RTR_FLAG/CAN_ERR_FLAG
// as the CanFrame says, len = dlc (at most 8 bytes of data are copied).
can_frame to_kernel(const CanFrame& f) noexcept;

// Errors that mean the interface is down or gone (not a transient).
bool interface_lost(int err) noexcept;

// Both clocks, read back to back.
struct ClockPair {
  std::int64_t realtime_ns{0};
  std::int64_t monotonic_ns{0};
  std::int64_t offset_ns() const noexcept { return realtime_ns - monotonic_ns; }
};
ClockPair read_clocks() noexcept;

// How long ago the kernel received a frame it stamped `stamp_realtime_ns`
// (SO_TIMESTAMPNS: CLOCK_REALTIME, the only clock the socket stamps with),
// judged at `now` on CLOCK_MONOTONIC. `last_offset_ns`: CLOCK_REALTIME -
// CLOCK_MONOTONIC at the previous drain. The frame was stamped under one of
// the two offsets (or under one in between, when the clock stepped more than
// once): of the monotonic times they give, the latest that is not in the
// future (1 ms of slack for slewing) is taken. A step of CLOCK_REALTIME
// (settimeofday, NTP) between the drains therefore never ages a frame: a
// frame seems at most the step younger than it is, and only when it is older
// than the step. Never negative.
std::int64_t frame_age_ns(std::int64_t stamp_realtime_ns, const ClockPair& now, std::int64_t last_offset_ns) noexcept;

struct ChannelOptions {
  static constexpr std::size_t kMaxRxIds = 4;
  std::string interface { "can0" };
  std::array<std::uint32_t, kMaxRxIds> rx_ids{};  // 11-bit IDs; matched in any format (mask without EFF/RTR)
  std::size_t rx_id_count{0};
  bool error_frames{false};  // CAN_RAW_ERR_FILTER = all classes
  std::uint32_t rcvbuf_bytes{262144};
  std::uint32_t sndbuf_bytes{65536};
  std::int64_t reattach_interval_ns{500'000'000};

  ChannelOptions& receive(std::initializer_list<std::uint32_t> ids) noexcept {
    rx_id_count = 0;
    for (const std::uint32_t id : ids) {
      if (rx_id_count < kMaxRxIds) rx_ids[rx_id_count++] = id;
    }
    return *this;
  }
};

// How one non-blocking receive call ended.
enum class RecvStatus : std::uint8_t {
  frame,     // frames were received, and more may be queued
  empty,     // the queue is empty (EAGAIN), or not attached
  error,     // another error (counted)
  lost,      // the interface is down or gone: detached, reattach scheduled
};

enum class SendStatus : std::uint8_t {
  sent,
  queue_full,  // ENOBUFS / EAGAIN: dropped, never waited on
  error,       // another error (counted)
  lost,        // the interface is down or gone: detached, reattach scheduled
  detached,    // not attached (lost earlier, reattach pending): nothing sent
};

struct DrainResult {
  std::size_t frames{0};  // frames handed to the callback
  std::size_t taken{0};   // messages taken from the socket: the frames and the reads of a bad size
  bool bound_hit{false};  // stopped at max_frames messages: more may be queued, left for the next drain
  bool lost{false};       // the interface was lost while draining
};

struct ChannelCounters {
  std::uint64_t rx_errors{0};     // recv errors and reads of a bad size
  std::uint64_t tx_errors{0};     // send errors other than a full queue
  std::uint64_t lost{0};          // times the interface was lost while attached
  std::uint64_t reattaches{0};
  std::uint64_t rx_overflows{0};  // frames the kernel dropped because the receive buffer was full (SO_RXQ_OVFL)
};

class Channel {
 public:
  // Messages one receive call (recvmmsg) takes at most.
  static constexpr std::size_t kRxBatch = 32;

  explicit Channel(ChannelOptions options);
  ~Channel();
  Channel(const Channel&) = delete;
  Channel& operator=(const Channel&) = delete;

  // Opens and binds the socket. False with `err` set (ENODEV: no such
  // interface, EAFNOSUPPORT: no CAN in this kernel); a socket already open is
  // closed first.
  bool open(int& err) noexcept;
  // Takes an already-open socket instead (non-blocking, datagrams of
  // CAN_MTU or CANFD_MTU bytes: e.g. one end of a socketpair(AF_UNIX,
  // SOCK_SEQPACKET) in tests, or a socket the caller set up itself). No
  // option is applied to it (its frames carry receive times only if the
  // caller set SO_TIMESTAMPNS). A lost adopted socket is reattached by open().
  void adopt(sys::Fd fd) noexcept;
  void close() noexcept;
  bool attached() const noexcept { return static_cast<bool>(fd_); }
  const ChannelOptions& options() const noexcept { return o_; }
  const ChannelCounters& counters() const noexcept { return counters_; }
  // SO_RCVBUF as the kernel applied it at the last open(): twice the request
  // (for its bookkeeping), capped by net.core.rmem_max; 0 before open().
  std::uint32_t effective_rcvbuf_bytes() const noexcept { return effective_rcvbuf_bytes_; }

  // IFF_UP of the interface from sysfs (true when sysfs cannot tell): a socket
  // binds to an interface that is down and every send then fails. Start-up only.
  bool interface_up() const;

  // When detached and the reattach interval has passed, tries to open again.
  // True when it reattached in this call (the caller resets what depends on
  // the link, e.g. its E2E receivers).
  bool maybe_reattach(std::int64_t now_ns) noexcept;

  // Takes messages from the socket until the queue is empty or `max_frames`
  // messages were taken, handing each frame to `on_frame(const CanFrame&)`
  // or `on_frame(const CanFrame&, std::int64_t rx_ns)`: rx_ns is when the
  // kernel received it, on the caller's clock (now_ns minus the frame's age
  // from its kernel timestamp, frame_age_ns; now_ns when the socket gives
  // none), so a frame that waited in the queue through a stall of the caller
  // is known to be old:
  // a bound, so that a flood cannot hold the caller's cycle; what is left
  // stays queued for the next drain (or is dropped by the kernel when the
  // receive buffer is full, counted in rx_overflows). A read of a bad size
  // counts toward the bound too. Each call takes up to kRxBatch messages.
  template <class OnFrame>
  DrainResult drain(std::int64_t now_ns, std::size_t max_frames, OnFrame&& on_frame) noexcept {
    DrainResult r;
    while (r.taken < max_frames) {
      std::size_t taken = 0;
      std::size_t frames = 0;
      const RecvStatus st = receive_batch(max_frames - r.taken, now_ns, taken, frames);
      r.taken += taken;
      for (std::size_t i = 0; i < frames; ++i) {
        ++r.frames;
        if constexpr (std::is_invocable_v<OnFrame&, const CanFrame&, std::int64_t>) {
          on_frame(static_cast<const CanFrame&>(rx_frames_[i]), now_ns - rx_ages_ns_[i]);
        } else {
          on_frame(static_cast<const CanFrame&>(rx_frames_[i]));
        }
      }
      switch (st) {
        case RecvStatus::frame: break;  // a full batch: more may be queued
        case RecvStatus::lost: r.lost = true; return r;
        case RecvStatus::empty:
        case RecvStatus::error: return r;
      }
    }
    r.bound_hit = true;
    return r;
  }

  // One non-blocking send.
  SendStatus send(const CanFrame& f, std::int64_t now_ns) noexcept;
  // One non-blocking send from a signal handler, on whatever socket is
  // attached now (none: nothing sent); touches nothing but an atomic and
  // send(2), so it may interrupt any other call. True when sent.
  bool send_from_signal_handler(const CanFrame& f) const noexcept;

 private:
  struct RxBuffers;  // the kernel structs of a batch (can_channel.cpp)

  // One recvmmsg of up to min(max_messages, kRxBatch) messages: `taken`
  // messages, `frames` of them valid CAN frames, decoded into rx_frames_.
  RecvStatus receive_batch(std::size_t max_messages, std::int64_t now_ns, std::size_t& taken,
                           std::size_t& frames) noexcept;
  void lose(std::int64_t now_ns) noexcept;

  void set_fd(sys::Fd fd) noexcept;

  ChannelOptions o_;
  sys::Fd fd_;
  std::atomic<int> signal_fd_{-1};  // fd_'s number for send_from_signal_handler (-1: none)
  static_assert(std::atomic<int>::is_always_lock_free, "read from a signal handler");
  std::int64_t next_reattach_ns_{0};
  ChannelCounters counters_{};
  std::uint32_t effective_rcvbuf_bytes_{0};
  std::uint32_t kernel_drops_{0};  // the socket's drop count at its last SO_RXQ_OVFL message
  bool have_offset_{false};        // last_offset_ns_ is from a drain of this socket
  std::int64_t last_offset_ns_{0}; // CLOCK_REALTIME - CLOCK_MONOTONIC at the last receive
  std::unique_ptr<RxBuffers> rx_;  // allocated by the constructor, never on the cycle path
  std::array<CanFrame, kRxBatch> rx_frames_{};
  std::array<std::int64_t, kRxBatch> rx_ages_ns_{};  // each frame's age at its receive (0: not stamped)
};

}  // namespace tank::drivers::can
