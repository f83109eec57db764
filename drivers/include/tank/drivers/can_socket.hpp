// The raw AF_CAN socket shared by tankd's SocketCAN driver and tank-plant:
// opening it (non-blocking, kernel filters for the RX IDs in any frame
// format, optional error frames, sized buffers) and converting kernel frames.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <initializer_list>

#include "tank/drivers/can_protocol.hpp"

namespace tank::drivers::can {

struct RawSocketOptions {
  const char* interface{"can0"};
  std::initializer_list<std::uint32_t> rx_ids{};  // 11-bit IDs; matched in any format (mask without EFF/RTR)
  bool error_frames{false};                       // CAN_RAW_ERR_FILTER = all classes
  std::uint32_t rcvbuf_bytes{262144};
  std::uint32_t sndbuf_bytes{65536};
};

// The socket's fd, or -1 with `err` set (ENODEV when there is no such interface).
int open_raw_socket(const RawSocketOptions& o, int& err) noexcept;

// A received kernel frame (CAN_MTU or CANFD_MTU bytes) as a CanFrame.
CanFrame from_kernel(const canfd_frame& k, bool fd) noexcept;

// Errors that mean the interface is down or gone (not a transient).
bool interface_lost(int err) noexcept;

}  // namespace tank::drivers::can
