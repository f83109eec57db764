#include "tank/drivers/can_socket.hpp"

#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>

namespace tank::drivers::can {

int open_raw_socket(const RawSocketOptions& o, int& err) noexcept {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    err = errno;
    return -1;
  }
  std::array<can_filter, 4> filters{};
  std::size_t n = 0;
  for (const std::uint32_t id : o.rx_ids) {
    if (n < filters.size()) filters[n++] = can_filter{id, CAN_SFF_MASK};
  }
  const can_err_mask_t err_mask = o.error_frames ? CAN_ERR_MASK : 0;
  const int enable = 1;
  const int rcvbuf = static_cast<int>(o.rcvbuf_bytes);
  const int sndbuf = static_cast<int>(o.sndbuf_bytes);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(o.interface));
  const bool ok =
      addr.can_ifindex != 0 &&
      ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(), static_cast<socklen_t>(n * sizeof(can_filter))) == 0 &&
      ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) == 0 &&
      ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &enable, sizeof enable) == 0 &&
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf) == 0 &&
      ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf) == 0 &&
      ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
  if (!ok) {
    err = addr.can_ifindex == 0 ? ENODEV : errno;
    ::close(fd);
    return -1;
  }
  return fd;
}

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

bool interface_lost(int err) noexcept {
  return err == ENETDOWN || err == ENODEV || err == ENXIO || err == ENETUNREACH || err == EBADF;
}

}  // namespace tank::drivers::can
