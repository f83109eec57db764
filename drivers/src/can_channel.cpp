#include "tank/drivers/can_channel.hpp"

#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <time.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>

namespace tank::drivers::can {

CanFrame from_kernel(const canfd_frame& k, bool fd) noexcept {
  CanFrame f;
  f.error = (k.can_id & CAN_ERR_FLAG) != 0;
  f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
  f.rtr = (k.can_id & CAN_RTR_FLAG) != 0;
  f.fd = fd;
  f.id = f.error ? (k.can_id & CAN_ERR_MASK) : f.extended ? (k.can_id & CAN_EFF_MASK) : (k.can_id & CAN_SFF_MASK);
  f.dlc = k.len;
  for (std::size_t i = 0; i < f.data.size() && i < k.len; ++i) f.data[i] = k.data[i];
  return f;
}

can_frame to_kernel(const CanFrame& f) noexcept {
  can_frame k{};
  if (f.error) {
    k.can_id = CAN_ERR_FLAG | (f.id & CAN_ERR_MASK);
  } else if (f.extended) {
    k.can_id = CAN_EFF_FLAG | (f.id & CAN_EFF_MASK);
  } else {
    k.can_id = f.id & CAN_SFF_MASK;
  }
  if (f.rtr) k.can_id |= CAN_RTR_FLAG;
  k.len = f.dlc;
  for (std::size_t i = 0; i < f.data.size() && i < sizeof k.data; ++i) k.data[i] = f.data[i];
  return k;
}

bool interface_lost(int err) noexcept {
  return err == ENETDOWN || err == ENODEV || err == ENXIO || err == ENETUNREACH || err == EBADF;
}

namespace {
std::int64_t to_ns(const timespec& t) noexcept {
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + static_cast<std::int64_t>(t.tv_nsec);
}
}  // namespace

ClockPair read_clocks() noexcept {
  timespec rt{};
  timespec mono{};
  ::clock_gettime(CLOCK_REALTIME, &rt);
  ::clock_gettime(CLOCK_MONOTONIC, &mono);
  return {to_ns(rt), to_ns(mono)};
}

std::int64_t frame_age_ns(std::int64_t stamp_realtime_ns, const ClockPair& now, std::int64_t last_offset_ns) noexcept {
  constexpr std::int64_t kSlackNs = 1'000'000;
  const std::int64_t limit = now.monotonic_ns + kSlackNs;
  const std::int64_t under_now = stamp_realtime_ns - now.offset_ns();
  const std::int64_t under_last = stamp_realtime_ns - last_offset_ns;
  std::int64_t mono = 0;
  bool found = false;
  for (const std::int64_t m : {under_now, under_last}) {
    if (m <= limit && (!found || m > mono)) {
      mono = m;
      found = true;
    }
  }
  if (!found) return 0;  // stamped in the future under both: take it as new
  return mono < now.monotonic_ns ? now.monotonic_ns - mono : 0;
}

// A batch's kernel structs: the buffers recvmmsg fills, each message with
// room for its SO_RXQ_OVFL and SO_TIMESTAMPNS control messages.
struct Channel::RxBuffers {
  static constexpr std::size_t kControlBytes = CMSG_SPACE(sizeof(std::uint32_t)) + CMSG_SPACE(sizeof(timespec));
  std::array<canfd_frame, kRxBatch> frames{};
  std::array<iovec, kRxBatch> iov{};
  std::array<mmsghdr, kRxBatch> msgs{};
  alignas(cmsghdr) std::array<std::array<unsigned char, kControlBytes>, kRxBatch> control{};
};

Channel::Channel(ChannelOptions options) : o_(std::move(options)), rx_(std::make_unique<RxBuffers>()) {
  for (std::size_t i = 0; i < kRxBatch; ++i) {
    rx_->iov[i].iov_base = &rx_->frames[i];
    rx_->iov[i].iov_len = sizeof(canfd_frame);
    rx_->msgs[i].msg_hdr.msg_iov = &rx_->iov[i];
    rx_->msgs[i].msg_hdr.msg_iovlen = 1;
  }
}

Channel::~Channel() = default;

void Channel::set_fd(sys::Fd fd) noexcept {
  signal_fd_.store(-1, std::memory_order_release);
  fd_ = std::move(fd);
  signal_fd_.store(fd_ ? fd_.get() : -1, std::memory_order_release);
}

bool Channel::send_from_signal_handler(const CanFrame& f) const noexcept {
  const int fd = signal_fd_.load(std::memory_order_acquire);
  if (fd < 0) return false;
  const can_frame k = to_kernel(f);
  const int saved = errno;
  const bool sent = ::send(fd, &k, sizeof k, MSG_DONTWAIT | MSG_NOSIGNAL) == static_cast<ssize_t>(sizeof k);
  errno = saved;
  return sent;
}

void Channel::adopt(sys::Fd fd) noexcept {
  close();
  set_fd(std::move(fd));
  kernel_drops_ = 0;
  have_offset_ = false;
}

bool Channel::open(int& err) noexcept {
  close();
  sys::Fd fd(::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW));
  if (!fd) {
    err = errno;
    return false;
  }
  std::array<can_filter, ChannelOptions::kMaxRxIds> filters{};
  for (std::size_t i = 0; i < o_.rx_id_count; ++i) filters[i] = can_filter{o_.rx_ids[i], CAN_SFF_MASK};
  const can_err_mask_t err_mask = o_.error_frames ? CAN_ERR_MASK : 0;
  const int enable = 1;
  const int rcvbuf = static_cast<int>(o_.rcvbuf_bytes);
  const int sndbuf = static_cast<int>(o_.sndbuf_bytes);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(o_.interface.c_str()));
  const bool ok = addr.can_ifindex != 0 &&
                  ::setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                               static_cast<socklen_t>(o_.rx_id_count * sizeof(can_filter))) == 0 &&
                  ::setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) == 0 &&
                  ::setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &enable, sizeof enable) == 0 &&
                  ::setsockopt(fd.get(), SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf) == 0 &&
                  ::setsockopt(fd.get(), SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf) == 0 &&
                  // The socket's drop count on every message: frames lost to a full buffer.
                  ::setsockopt(fd.get(), SOL_SOCKET, SO_RXQ_OVFL, &enable, sizeof enable) == 0 &&
                  // The kernel's receive time on every frame: a frame that
                  // waited in the queue (the caller stalled) is known as old.
                  ::setsockopt(fd.get(), SOL_SOCKET, SO_TIMESTAMPNS, &enable, sizeof enable) == 0 &&
                  ::bind(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
  if (!ok) {
    err = addr.can_ifindex == 0 ? ENODEV : errno;
    return false;
  }
  int applied = 0;
  socklen_t len = sizeof applied;
  if (::getsockopt(fd.get(), SOL_SOCKET, SO_RCVBUF, &applied, &len) == 0 && applied > 0) {
    effective_rcvbuf_bytes_ = static_cast<std::uint32_t>(applied);
  }
  set_fd(std::move(fd));
  kernel_drops_ = 0;  // a new socket counts its drops from 0
  have_offset_ = false;
  return true;
}

void Channel::close() noexcept { set_fd(sys::Fd{}); }

bool Channel::interface_up() const {
  std::ifstream in("/sys/class/net/" + o_.interface + "/flags");
  std::string text;
  if (!(in >> text)) return true;  // no sysfs: let send() find out
  return (std::stoul(text, nullptr, 16) & IFF_UP) != 0;
}

void Channel::lose(std::int64_t now_ns) noexcept {
  if (fd_) ++counters_.lost;
  close();
  next_reattach_ns_ = now_ns + o_.reattach_interval_ns;
}

bool Channel::maybe_reattach(std::int64_t now_ns) noexcept {
  if (fd_ || now_ns < next_reattach_ns_) return false;
  int err = 0;
  if (!open(err)) {
    next_reattach_ns_ = now_ns + o_.reattach_interval_ns;
    return false;
  }
  ++counters_.reattaches;
  return true;
}

RecvStatus Channel::receive_batch(std::size_t max_messages, std::int64_t now_ns, std::size_t& taken,
                                  std::size_t& frames) noexcept {
  taken = 0;
  frames = 0;
  if (!fd_) return RecvStatus::empty;
  const std::size_t want = max_messages < kRxBatch ? max_messages : kRxBatch;
  for (std::size_t i = 0; i < want; ++i) {
    msghdr& h = rx_->msgs[i].msg_hdr;
    h.msg_control = rx_->control[i].data();
    h.msg_controllen = rx_->control[i].size();
    h.msg_flags = 0;
    rx_->msgs[i].msg_len = 0;
  }
  int n = 0;
  do {
    n = ::recvmmsg(fd_.get(), rx_->msgs.data(), static_cast<unsigned>(want), MSG_DONTWAIT, nullptr);
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return RecvStatus::empty;
    ++counters_.rx_errors;
    if (interface_lost(errno)) {
      lose(now_ns);
      return RecvStatus::lost;
    }
    return RecvStatus::error;
  }
  taken = static_cast<std::size_t>(n);
  const ClockPair clocks = read_clocks();
  const std::int64_t last_offset = have_offset_ ? last_offset_ns_ : clocks.offset_ns();
  last_offset_ns_ = clocks.offset_ns();
  have_offset_ = true;
  for (std::size_t i = 0; i < taken; ++i) {
    msghdr& h = rx_->msgs[i].msg_hdr;
    std::int64_t age_ns = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        counters_.rx_overflows += static_cast<std::uint32_t>(drops - kernel_drops_);  // modulo 2^32, as the kernel counts
        kernel_drops_ = drops;
      } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec stamp{};
        std::memcpy(&stamp, CMSG_DATA(c), sizeof stamp);
        age_ns = frame_age_ns(to_ns(stamp), clocks, last_offset);
      }
    }
    const unsigned len = rx_->msgs[i].msg_len;
    if ((len != CAN_MTU && len != CANFD_MTU) || (h.msg_flags & MSG_TRUNC) != 0) {
      ++counters_.rx_errors;  // skipped, but taken: it counts toward the bound
      continue;
    }
    rx_ages_ns_[frames] = age_ns;
    rx_frames_[frames++] = from_kernel(rx_->frames[i], len == CANFD_MTU);
  }
  // Fewer than asked: the queue is empty now.
  return taken == want ? RecvStatus::frame : RecvStatus::empty;
}

SendStatus Channel::send(const CanFrame& f, std::int64_t now_ns) noexcept {
  if (!fd_) return SendStatus::detached;
  const can_frame k = to_kernel(f);
  const ssize_t n = ::send(fd_.get(), &k, sizeof k, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(sizeof k)) return SendStatus::sent;
  const int err = n < 0 ? errno : EIO;
  if (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK) return SendStatus::queue_full;
  ++counters_.tx_errors;
  if (interface_lost(err)) {
    lose(now_ns);
    return SendStatus::lost;
  }
  return SendStatus::error;
}

}  // namespace tank::drivers::can
