// CAN frames as the SocketCAN driver gets them: each record of the input is
// a kernel frame (from_kernel, route_rx) handed to tankd's E2E receivers
// (LevelSensor, PumpStatus) or to the pump's (PumpCommand), a poll(), or a
// reset(), after a clock step. A reference model of the E2E rules in
// can_protocol.hpp, with its own bitwise CRC, predicts every result.
//
// Record (15 bytes): byte 0 op (bits 0-1: 0 frame to tankd's receivers,
// 1 frame to the pump's, 2 poll, 3 reset; bit 2 read as CAN FD; bit 3 write
// the correct CRC into byte 7 first; bits 4-7 e: the clock advances by
// byte 14 << (2 e) ns); bytes 1-4 can_id (little-endian, with the
// EFF/RTR/ERR flags); byte 5 len; bytes 6-13 data.
//
// Checks per frame: status, counter, skipped, resynchronised and value as the
// model says; a frame with a bad CRC (or any failed check) is never
// accepted; an accepted frame re-encodes to itself; exactly one counter per
// frame; a single flipped bit in an accepted frame is a CRC mismatch. Per
// record also: encode -> decode round trips of the record's bytes as data
// and as physical values.
#include <linux/can.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>

#include "fuzz_targets.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/drivers/can_channel.hpp"

namespace tank::fuzz {

namespace {

using namespace tank::drivers::can;

constexpr std::size_t kRecordBytes = 15;
constexpr std::int64_t kTimeout_ns = 100'000'000;

// CRC-8/SAE-J1850 bit by bit, independent of the table in can_protocol.cpp.
// Bitwise, independent of the decoder's table: the message's data ID (low
// byte, high byte) then bytes 0-6 (protocol version 2).
std::uint8_t reference_crc(std::uint16_t data_id, const std::uint8_t* p, std::size_t n) {
  std::uint8_t c = 0xFF;
  auto feed = [&c](std::uint8_t byte) {
    c ^= byte;
    for (int b = 0; b < 8; ++b) c = static_cast<std::uint8_t>((c & 0x80) != 0 ? (c << 1) ^ 0x1D : c << 1);
  };
  feed(static_cast<std::uint8_t>(data_id & 0xFF));
  feed(static_cast<std::uint8_t>(data_id >> 8));
  for (std::size_t i = 0; i < n; ++i) feed(p[i]);
  return static_cast<std::uint8_t>(c ^ 0xFF);
}

std::string hex(const CanFrame& f) {
  // Appended piecewise: GCC 12 at -O3 warns falsely (-Wrestrict) inside
  // std::string's operator+ on "literal" + std::string&&.
  std::string s = "id ";
  s += std::to_string(f.id);
  s += " dlc ";
  s += std::to_string(f.dlc);
  s += " data";
  for (auto b : f.data) {
    s += ' ';
    s += std::to_string(b);
  }
  return s;
}

template <class T>
std::uint8_t reserved_flag_mask();
template <>
std::uint8_t reserved_flag_mask<LevelSensorData>() {
  return 0xFE;
}
template <>
std::uint8_t reserved_flag_mask<PumpCommandData>() {
  return 0xF0;
}
template <>
std::uint8_t reserved_flag_mask<PumpStatusData>() {
  return 0x00;
}

template <class T>
constexpr MessageType message_type() {
  if constexpr (std::is_same_v<T, LevelSensorData>) return MessageType::level_sensor;
  if constexpr (std::is_same_v<T, PumpCommandData>) return MessageType::pump_command;
  return MessageType::pump_status;
}

// What the decoder must say, from the header's rules in their order.
template <class T>
RxStatus expected_decode(const CanFrame& f, std::uint32_t id) {
  if (f.error) return RxStatus::error_frame;
  if (f.extended) return RxStatus::extended_id;
  if (f.rtr) return RxStatus::rtr;
  if (f.fd) return RxStatus::fd;
  if (f.id != id) return RxStatus::foreign_id;
  if (f.dlc != kFrameDlc) return RxStatus::wrong_dlc;
  if (reference_crc(data_id_of(message_type<T>()), f.data.data(), 7) != f.data[7]) return RxStatus::crc_mismatch;
  // Byte 5 is reserved but in PumpStatus (the pump's command timeout).
  const bool byte5_reserved = !std::is_same_v<T, PumpStatusData>;
  if ((f.data[4] & reserved_flag_mask<T>()) != 0 || (byte5_reserved && f.data[5] != 0) || (f.data[6] & 0xF0) != 0)
    return RxStatus::reserved_nonzero;
  if constexpr (std::is_same_v<T, PumpCommandData>) {
    if (((f.data[4] >> 1) & 0x03) > 2) return RxStatus::reserved_nonzero;
  }
  return RxStatus::accepted;
}

Decoded<LevelSensorData> decode(const CanFrame& f, std::uint32_t id, LevelSensorData*) {
  return decode_level_sensor(f, id);
}
Decoded<PumpCommandData> decode(const CanFrame& f, std::uint32_t id, PumpCommandData*) {
  return decode_pump_command(f, id);
}
Decoded<PumpStatusData> decode(const CanFrame& f, std::uint32_t id, PumpStatusData*) {
  return decode_pump_status(f, id);
}

// The receiver's state as the header describes it.
struct Model {
  bool clock_started{false};
  std::int64_t last_valid_ns{0};
  bool have_counter{false};
  std::uint8_t last_counter{0};
  bool in_timeout{false};
  std::uint64_t timeouts{0};

  bool enter_timeout_if_late(std::int64_t now_ns) {
    if (!clock_started) {
      clock_started = true;
      last_valid_ns = now_ns;
    }
    if (!in_timeout && now_ns - last_valid_ns > kTimeout_ns) {
      in_timeout = true;
      ++timeouts;
      return true;
    }
    return false;
  }
};

template <class T>
struct Checked {
  E2eReceiver<T> rx;
  Model model;
};

template <class T>
void check_receive(Checked<T>& c, const CanFrame& f, std::int64_t now_ns) {
  const E2eCounters before = c.rx.counters();
  const std::optional<T> last_before = c.rx.last_value();
  const RxResult<T> r = c.rx.receive(f, now_ns);
  const E2eCounters& after = c.rx.counters();
  c.model.enter_timeout_if_late(now_ns);

  RxStatus want = expected_decode<T>(f, c.rx.id());
  std::uint8_t skipped = 0;
  bool resync = false;
  const auto counter = static_cast<std::uint8_t>(f.data[6] & 0x0F);
  if (want == RxStatus::accepted) {
    const auto delta = static_cast<std::uint8_t>((counter - c.model.last_counter) & 0x0F);
    if (c.model.have_counter && delta == 0) {
      want = RxStatus::repetition;
    } else {
      resync = !c.model.have_counter || c.model.in_timeout;
      if (!resync && delta != 1) skipped = static_cast<std::uint8_t>(delta - 1);
      c.model.have_counter = true;
      c.model.last_counter = counter;
      c.model.last_valid_ns = now_ns;
      c.model.in_timeout = false;
    }
  }
  FUZZ_CHECK(r.status == want,
             std::string("status ") + to_string(r.status) + ", model says " + to_string(want) + " for " + hex(f));
  FUZZ_CHECK(r.value.has_value() == (r.status == RxStatus::accepted), "value set on a rejected frame");
  FUZZ_CHECK(after.timeouts == c.model.timeouts, "timeouts counted differently from the model");
  if (r.status == RxStatus::accepted) {
    FUZZ_CHECK(reference_crc(data_id_of(message_type<T>()), f.data.data(), 7) == f.data[7],
               "accepted a frame with a bad CRC: " + hex(f));
    FUZZ_CHECK(r.counter == counter && r.skipped == skipped && r.resynchronised == resync,
               "sequence result differs from the model for " + hex(f));
    FUZZ_CHECK(encode(*r.value, r.counter, c.rx.id()) == f, "accepted frame does not re-encode to itself: " + hex(f));
    FUZZ_CHECK(c.rx.last_value() == r.value, "last_value is not the accepted value");
    FUZZ_CHECK(after.accepted == before.accepted + 1 && after.rejected() == before.rejected(), "counters on accept");
    FUZZ_CHECK(
        after.sequence == before.sequence + (skipped != 0 ? 1 : 0) && after.lost_frames == before.lost_frames + skipped,
        "sequence counters");
    // Any single flipped bit is a CRC mismatch (CRC-8 detects every 1-bit error).
    const unsigned bit = (f.data[0] ^ f.data[3]) & 63U;
    CanFrame flipped = f;
    flipped.data[bit / 8] = static_cast<std::uint8_t>(flipped.data[bit / 8] ^ (1U << (bit % 8)));
    FUZZ_CHECK(decode(flipped, c.rx.id(), static_cast<T*>(nullptr)).status == RxStatus::crc_mismatch,
               "one flipped bit not detected: " + hex(flipped));
  } else {
    FUZZ_CHECK(after.accepted == before.accepted && after.rejected() == before.rejected() + 1,
               std::string("a rejected frame is not counted once: ") + to_string(r.status));
    FUZZ_CHECK(c.rx.last_value() == last_before, "a rejected frame changed last_value");
    FUZZ_CHECK(after.sequence == before.sequence && after.lost_frames == before.lost_frames, "sequence on reject");
  }
}

template <class T>
void check_poll(Checked<T>& c, std::int64_t now_ns) {
  const TimeoutStatus s = c.rx.poll(now_ns);
  const bool newly = c.model.enter_timeout_if_late(now_ns);
  FUZZ_CHECK(s.newly == newly && s.timed_out == c.model.in_timeout, "poll differs from the model");
  FUZZ_CHECK(s.age_ns == std::max<std::int64_t>(0, now_ns - c.model.last_valid_ns), "poll age");
  FUZZ_CHECK(c.rx.counters().timeouts == c.model.timeouts, "timeouts after poll");
}

template <class T>
void do_reset(Checked<T>& c, std::int64_t now_ns) {
  c.rx.reset(now_ns);
  c.model.clock_started = true;
  c.model.last_valid_ns = now_ns;
  c.model.have_counter = false;
  c.model.in_timeout = false;
}

void check_error_frame(const CanFrame& f) {
  const ErrorFrameInfo e = classify_error_frame(f);
  FUZZ_CHECK(e.is_error_frame == f.error, "classify_error_frame on a data frame");
  if (!f.error) return;
  FUZZ_CHECK(e.bus_off == ((f.id & err::kBusOff) != 0), "bus_off bit");
  if (e.bus_off) FUZZ_CHECK(e.state == BusState::bus_off, "bus-off not reported as the state");
  if (!e.bus_off && (e.rx_passive || e.tx_passive)) FUZZ_CHECK(e.state == BusState::error_passive, "error passive");
}

// Encode -> decode of the record's bytes taken as message data and as a
// physical value.
void check_round_trips(const std::uint8_t* r) {
  std::uint32_t u = 0;
  std::memcpy(&u, r + 1, sizeof u);
  const auto counter = static_cast<std::uint8_t>(r[5]);
  const LevelSensorData ls{u, (r[6] & 1) != 0};
  const auto dl = decode_level_sensor(encode(ls, counter));
  FUZZ_CHECK(dl.status == RxStatus::accepted && dl.data == ls && dl.counter == (counter & 0x0F), "LevelSensor");
  const PumpMode mode = (r[6] & 2) != 0 ? PumpMode::ftc : (r[6] & 8) != 0 ? PumpMode::active_ftc : PumpMode::nominal;
  const PumpCommandData pc{u, (r[6] & 1) != 0, mode, (r[6] & 4) != 0};
  const auto dc = decode_pump_command(encode(pc, counter));
  FUZZ_CHECK(dc.status == RxStatus::accepted && dc.data == pc, "PumpCommand");
  const PumpStatusData ps{u, r[7]};
  const auto dp = decode_pump_status(encode(ps, counter));
  FUZZ_CHECK(dp.status == RxStatus::accepted && dp.data == ps, "PumpStatus");

  double v = 0.0;
  std::memcpy(&v, r + 6, sizeof v);
  const Quantized q = level_m_to_um(v);
  if (std::isnan(v)) {
    FUZZ_CHECK(q.conversion == Conversion::not_a_number && q.value == 0, "NaN level");
  } else if (q.conversion == Conversion::ok) {
    FUZZ_CHECK(std::fabs(um_to_m(q.value) - v) <= 0.5e-6 + 8 * std::numeric_limits<double>::epsilon() * std::fabs(v),
               "level quantized by more than 0.5 um");
  } else {
    FUZZ_CHECK(q.conversion == (v < 0 ? Conversion::saturated_low : Conversion::saturated_high), "saturation side");
  }
  const EncodedFrame e = encode_level_sensor(v, true, counter);
  FUZZ_CHECK(e.conversion == q.conversion, "encode_level_sensor conversion");
  const auto de = decode_level_sensor(e.frame);
  FUZZ_CHECK(de.status == RxStatus::accepted && de.data.level_um == q.value, "encode_level_sensor round trip");
}

}  // namespace

int can_one_input(const std::uint8_t* data, std::size_t size) {
  Checked<LevelSensorData> level{{kDefaultCanIds.level_sensor, kTimeout_ns}, {}};
  Checked<PumpStatusData> status{{kDefaultCanIds.pump_status, kTimeout_ns}, {}};
  Checked<PumpCommandData> pump{{kDefaultCanIds.pump_command, kTimeout_ns}, {}};
  std::int64_t now_ns = 0;
  for (std::size_t off = 0; off + kRecordBytes <= size; off += kRecordBytes) {
    const std::uint8_t* r = data + off;
    now_ns += static_cast<std::int64_t>(r[14]) << (2 * (r[0] >> 4));
    check_round_trips(r);

    canfd_frame k{};
    std::memcpy(&k.can_id, r + 1, sizeof k.can_id);
    k.len = r[5];
    std::memcpy(k.data, r + 6, 8);
    if ((r[0] & 0x08) != 0) {
      // The CRC of the message the frame goes to: op 1 is a pump command;
      // op 0 is routed by ID (pump status, else level sensor).
      const bool to_status = (r[0] & 0x03) == 0 && (k.can_id & CAN_SFF_MASK) == kDefaultCanIds.pump_status;
      const MessageType t = (r[0] & 0x03) == 1 ? MessageType::pump_command
                            : to_status        ? MessageType::pump_status
                                               : MessageType::level_sensor;
      k.data[7] = reference_crc(data_id_of(t), k.data, 7);
    }
    const bool fd = (r[0] & 0x04) != 0;
    const CanFrame f = from_kernel(k, fd);
    FUZZ_CHECK(f.dlc == k.len && f.fd == fd, "from_kernel length/format");
    for (std::size_t i = 0; i < 8; ++i) {
      FUZZ_CHECK(f.data[i] == (i < k.len ? k.data[i] : 0), "from_kernel data beyond len");
    }

    switch (r[0] & 0x03) {
      case 0:
        switch (route_rx(f)) {
          case RxRoute::error_frame:
            FUZZ_CHECK(f.error, "routed a data frame as an error frame");
            check_error_frame(f);
            break;
          case RxRoute::pump_status:
            FUZZ_CHECK(!f.error && f.id == kDefaultCanIds.pump_status, "route to pump status");
            check_receive(status, f, now_ns);
            break;
          case RxRoute::level_sensor:
            FUZZ_CHECK(!f.error && f.id != kDefaultCanIds.pump_status, "route to level sensor");
            check_receive(level, f, now_ns);
            break;
        }
        break;
      case 1: check_receive(pump, f, now_ns); break;
      case 2:
        check_poll(level, now_ns);
        check_poll(status, now_ns);
        check_poll(pump, now_ns);
        break;
      case 3:
        do_reset(level, now_ns);
        do_reset(status, now_ns);
        break;
    }
  }
  return 0;
}

}  // namespace tank::fuzz
