// The rig's CAN protocol: frame layout, CRC, encoders, decoders and the E2E
// (end-to-end) receivers that guard every received message. Pure code: no
// sockets, no linux/can.h, no allocation and no exceptions on the cycle path
// (generate_dbc() alone allocates; it is for tools and tests). The SocketCAN
// driver converts struct can_frame <-> CanFrame and calls these functions.
//
// Wire format (classic CAN, 11-bit IDs, DLC 8, little-endian):
//
//   ID (default)       dir             bytes 0-3          byte 4                    5   6 (low nibble)  7
//   0x110 LevelSensor  sensor -> tankd level um (u32)     bit0 measurement valid    0   counter 0-15    CRC
//   0x210 PumpCommand  tankd -> pump   flow uL/s (u32)    bit0 enable, bits1-2 mode 0   counter 0-15    CRC
//                                                         (0 nominal, 1 ftc, 2
//                                                         active_ftc), bit3 safe state
//   0x211 PumpStatus   pump -> tankd   delivered uL/s     fault bits (8, pump's)    T   counter 0-15    CRC
//
// T (PumpStatus byte 5): the pump's command timeout in units of 10 ms (1-255:
// 10-2550 ms; 0: not reported). Every bit not listed is reserved and must be
// 0 (byte 5 of LevelSensor and PumpCommand, the high nibble of byte 6, byte 4
// bits 1-7 / 4-7; PumpCommand mode value 3 is reserved too).
//
// CRC (protocol version 2) = CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout
// 0xFF, not reflected; check value 0x4B) over the message type's 16-bit data
// ID (low byte, then high byte; kMessages) followed by bytes 0-6, as AUTOSAR
// E2E profile 1 folds its data ID in. LevelSensor and PumpCommand share a
// layout: without the data ID a valid frame of one sent on the other's ID
// would pass every check. The data IDs differ pairwise only in their low 8
// bits, so the CRCs of one payload under two data IDs differ by a non-zero
// constant (the XOR of the IDs, a polynomial of degree < 8, is not a multiple
// of the generator): a valid frame of one type fails the CRC on every other
// type's ID, for every payload (static_assert below; tests check it too).
// config/tank.dbc describes the same layout (generate_dbc() reproduces it
// byte for byte).
//
// E2E checks (E2eReceiver, one per received message), by IEC 61784-3
// communication error class, each counted in E2eCounters:
//
//   corruption             CRC mismatch (crc), DLC != 8 (dlc), a reserved bit
//                          or byte non-zero (reserved)                -> rejected
//   unintended repetition  counter == the last accepted frame's (repetition) -> rejected
//   incorrect sequence     counter advanced by 2..15 instead of 1 (mod 16):
//                          ACCEPTED - it is the newest valid data, and older
//                          data would be worth less - but counted (sequence)
//                          and the skipped frames counted as lost (lost_frames,
//                          RxResult::skipped). A gap of 16 (or 16k+1) frames
//                          aliases to a repetition (or to in-sequence): the
//                          timeout is what bounds the age of the data.
//   loss / unacceptable    no accepted frame for more than timeout_ns
//   delay                  (timeouts, once per silence; see poll()). The
//                          first frame after a timeout re-synchronises: any
//                          counter other than the last accepted one is
//                          accepted without a sequence error (the gap is
//                          unknown modulo 16 and is already counted as a
//                          timeout); an equal counter is still a repetition.
//   insertion, masquerade, frame on another ID (foreign_id), an extended (29-bit)
//   addressing             ID (extended_id), a remote frame (rtr), a CAN FD
//                          frame (fd)                                 -> rejected
//
// A controller error frame (CAN_ERR_FLAG) is not data: it is rejected and
// counted (error_frames); classify_error_frame() says what it reports.
// A rejected frame changes nothing but the counters: its value is never
// returned (RxResult::value is set only on RxStatus::accepted) and it resets
// neither the sequence nor the timeout.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "tank/control/control_mode.hpp"
#include "tank/control/name_table.hpp"

namespace tank::drivers::can {

// --- IDs --------------------------------------------------------------------

inline constexpr std::uint32_t kStandardIdMax = 0x7FF;

struct CanIds {
  std::uint32_t level_sensor{0x110};
  std::uint32_t pump_command{0x210};
  std::uint32_t pump_status{0x211};
};

inline constexpr CanIds kDefaultCanIds{};

// The protocol's version: the DBC's VERSION string. 2: the data ID in the CRC,
// PumpStatus byte 5 carries the pump's command timeout.
inline constexpr unsigned kProtocolVersion = 2;

// --- Message types and their data IDs -----------------------------------------

enum class MessageType : std::uint8_t { level_sensor, pump_command, pump_status };

struct MessageInfo {
  MessageType value;
  std::string_view name;      // snake_case, as in config keys (driver.socketcan.<name>_id)
  std::string_view frame;     // the DBC's message name
  std::uint16_t data_id;      // folded into the CRC (see the header comment)
  std::uint32_t default_id;   // the CAN ID by default
  std::string_view meaning;
};

inline constexpr MessageInfo kMessages[] = {
    {MessageType::level_sensor, "level_sensor", "LevelSensor", 0x5401, kDefaultCanIds.level_sensor,
     "tank level, sensor to tankd"},
    {MessageType::pump_command, "pump_command", "PumpCommand", 0x5402, kDefaultCanIds.pump_command,
     "pump command, tankd to pump"},
    {MessageType::pump_status, "pump_status", "PumpStatus", 0x5403, kDefaultCanIds.pump_status,
     "pump status, pump to tankd (optional)"},
};
static_assert(control::valid_name_table(kMessages), "one row per MessageType, in its order, with unique names");

constexpr std::uint16_t data_id_of(MessageType t) noexcept {
  return kMessages[static_cast<std::size_t>(t)].data_id;
}

// The data IDs keep frames of different types apart for every payload: equal
// high bytes and distinct low bytes (see the header comment).
constexpr bool data_ids_separate_every_payload() noexcept {
  for (const auto& a : kMessages) {
    for (const auto& b : kMessages) {
      if (a.value == b.value) continue;
      if ((a.data_id >> 8) != (b.data_id >> 8) || (a.data_id & 0xFF) == (b.data_id & 0xFF)) return false;
    }
  }
  return true;
}
static_assert(data_ids_separate_every_payload(), "data IDs must differ, and only in their low byte");

// True when every ID fits 11 bits and the three are distinct.
bool valid_ids(const CanIds& ids) noexcept;

// --- Frame ------------------------------------------------------------------

inline constexpr std::uint8_t kFrameDlc = 8;

// What the driver makes of a struct can_frame / canfd_frame:
//   id       can_id & CAN_EFF_MASK (extended) or & CAN_SFF_MASK; for an error
//            frame can_id & CAN_ERR_MASK (the CAN_ERR_* class bits)
//   extended can_id & CAN_EFF_FLAG     rtr   can_id & CAN_RTR_FLAG
//   error    can_id & CAN_ERR_FLAG     fd    read as a canfd_frame (CANFD_MTU)
//   dlc      len (a classic frame's len8_dlc 9..15 may be passed as is)
//   data     the first 8 data bytes (zero beyond len)
struct CanFrame {
  std::uint32_t id{0};
  bool extended{false};
  bool rtr{false};
  bool fd{false};
  bool error{false};
  std::uint8_t dlc{0};
  std::array<std::uint8_t, 8> data{};

  friend bool operator==(const CanFrame&, const CanFrame&) = default;
};

// --- CRC --------------------------------------------------------------------

// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, xorout 0xFF, not reflected.
// crc8_j1850("123456789", 9) == 0x4B.
std::uint8_t crc8_j1850(const std::uint8_t* p, std::size_t n) noexcept;

// CRC-8/SAE-J1850 of `data_id` (low byte, high byte) then p[0..n).
std::uint8_t crc8_j1850_with_data_id(std::uint16_t data_id, const std::uint8_t* p, std::size_t n) noexcept;

// The CRC byte 7 of a frame of type `t` must carry: over t's data ID and data[0..6].
std::uint8_t frame_crc(const CanFrame& f, MessageType t) noexcept;

// --- Physical <-> wire units -------------------------------------------------

enum class Conversion : std::uint8_t {
  ok,
  saturated_low,
  saturated_high,
  not_a_number,
};

struct ConversionInfo {
  Conversion value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr ConversionInfo kConversions[] = {
    {Conversion::ok, "ok", "in range, rounded to the nearest unit (half away from zero)"},
    {Conversion::saturated_low, "saturated_low", "below 0 (or -inf): sent as 0"},
    {Conversion::saturated_high, "saturated_high", "above 4294967295 units (or +inf): sent as 4294967295"},
    {Conversion::not_a_number, "not_a_number", "NaN: sent as 0"},
};
static_assert(control::valid_name_table(kConversions), "one row per Conversion, in its order, with unique names");

constexpr const char* to_string(Conversion c) noexcept { return control::name_of(kConversions, c); }

struct Quantized {
  std::uint32_t value{0};
  Conversion conversion{Conversion::ok};
};

inline constexpr double kMicrometresPerMetre = 1e6;
inline constexpr double kMicrolitresPerCubicMetre = 1e9;

Quantized level_m_to_um(double level_m) noexcept;
Quantized flow_m3_s_to_ul_s(double flow_m3_s) noexcept;
double um_to_m(std::uint32_t um) noexcept;
double ul_s_to_m3_s(std::uint32_t ul_s) noexcept;

// --- Messages (wire units) ---------------------------------------------------

// Wire values of the mode bits (independent of control::ControlMode; the
// table maps each law to its value). They say which law computed the flow;
// the pump treats them alike.
enum class PumpMode : std::uint8_t { nominal = 0, ftc = 1, active_ftc = 2 };

struct PumpModeInfo {
  PumpMode value;                // on the wire
  control::ControlMode law;      // the law it reports
  std::string_view dbc_label;    // the DBC's VAL_ text for it
};

inline constexpr PumpModeInfo kPumpModes[] = {
    {PumpMode::nominal, control::ControlMode::nominal, "Nominal"},
    {PumpMode::ftc, control::ControlMode::ftc, "FTC"},
    {PumpMode::active_ftc, control::ControlMode::active_ftc, "ActiveFTC"},
};
static_assert(control::rows_in_enum_order(kPumpModes), "one row per PumpMode, in its order");

// The wire value that reports law `m` (nominal's for a law without one).
constexpr PumpMode pump_mode_of(control::ControlMode m) noexcept {
  for (const auto& r : kPumpModes) {
    if (r.law == m) return r.value;
  }
  return PumpMode::nominal;
}

struct LevelSensorData {
  std::uint32_t level_um{0};
  bool valid{false};  // the sensor's measurement-valid bit
  double level_m() const noexcept { return um_to_m(level_um); }
  friend bool operator==(const LevelSensorData&, const LevelSensorData&) = default;
};

struct PumpCommandData {
  std::uint32_t flow_ul_s{0};
  bool enable{false};
  PumpMode mode{PumpMode::nominal};
  bool safe_state{true};
  double flow_m3_s() const noexcept { return ul_s_to_m3_s(flow_ul_s); }
  friend bool operator==(const PumpCommandData&, const PumpCommandData&) = default;
};

// PumpStatus byte 5: the pump's command timeout, in these units; 0 = not reported.
inline constexpr std::uint32_t kPumpTimeoutUnitMs = 10;

struct PumpStatusData {
  std::uint32_t delivered_ul_s{0};
  std::uint8_t faults{0};  // the pump's fault bits, passed through
  // The pump's command timeout in kPumpTimeoutUnitMs (0: not reported): how long
  // it holds its last command before it goes to flow 0 (docs/protocols.md).
  std::uint8_t command_timeout_10ms{0};
  // The timeout in ms (0: not reported).
  std::uint32_t command_timeout_ms() const noexcept { return command_timeout_10ms * kPumpTimeoutUnitMs; }
  double delivered_m3_s() const noexcept { return ul_s_to_m3_s(delivered_ul_s); }
  friend bool operator==(const PumpStatusData&, const PumpStatusData&) = default;
};

// --- Encoders ----------------------------------------------------------------
// A standard data frame, DLC 8, reserved bits 0, counter & 0x0F in byte 6,
// the CRC in byte 7. The ID is not checked (see valid_ids()).

CanFrame encode(const LevelSensorData& d, std::uint8_t counter,
                std::uint32_t id = kDefaultCanIds.level_sensor) noexcept;
CanFrame encode(const PumpCommandData& d, std::uint8_t counter,
                std::uint32_t id = kDefaultCanIds.pump_command) noexcept;
CanFrame encode(const PumpStatusData& d, std::uint8_t counter, std::uint32_t id = kDefaultCanIds.pump_status) noexcept;

// From physical units: the value rounded to 1 um / 1 uL/s, saturated, NaN -> 0;
// `conversion` says which.
struct EncodedFrame {
  CanFrame frame;
  Conversion conversion{Conversion::ok};
};

EncodedFrame encode_level_sensor(double level_m, bool valid, std::uint8_t counter,
                                 std::uint32_t id = kDefaultCanIds.level_sensor) noexcept;
EncodedFrame encode_pump_command(double flow_m3_s, bool enable, PumpMode mode, bool safe_state, std::uint8_t counter,
                                 std::uint32_t id = kDefaultCanIds.pump_command) noexcept;
EncodedFrame encode_pump_status(double delivered_m3_s, std::uint8_t faults, std::uint8_t counter,
                                std::uint32_t id = kDefaultCanIds.pump_status,
                                std::uint8_t command_timeout_10ms = 0) noexcept;

// --- Decoders ----------------------------------------------------------------

enum class RxStatus : std::uint8_t {
  accepted,
  // corruption
  crc_mismatch,
  wrong_dlc,
  reserved_nonzero,
  // unintended repetition (E2eReceiver only; a decoder never returns it)
  repetition,
  // insertion / masquerade / addressing
  foreign_id,
  extended_id,
  rtr,
  fd,
  // a controller error frame (classify_error_frame())
  error_frame,
};

const char* to_string(RxStatus s) noexcept;

template <class T>
struct Decoded {
  RxStatus status{RxStatus::crc_mismatch};
  std::uint8_t counter{0};  // valid from the CRC check on (i.e. for accepted frames)
  T data{};                 // valid only when status == accepted (else value-initialised)
};

// Checks, in this order: error frame, extended ID, RTR, FD, ID, DLC, CRC,
// reserved bits. The first failing check is the status.
Decoded<LevelSensorData> decode_level_sensor(const CanFrame& f,
                                             std::uint32_t id = kDefaultCanIds.level_sensor) noexcept;
Decoded<PumpCommandData> decode_pump_command(const CanFrame& f,
                                             std::uint32_t id = kDefaultCanIds.pump_command) noexcept;
Decoded<PumpStatusData> decode_pump_status(const CanFrame& f, std::uint32_t id = kDefaultCanIds.pump_status) noexcept;

// --- TX sequencer ------------------------------------------------------------

// The rolling counter of one transmitted message: 0, 1, ..., 15, 0, ...
class TxSequencer {
 public:
  explicit TxSequencer(std::uint8_t first = 0) noexcept : next_(static_cast<std::uint8_t>(first & 0x0F)) {}
  // The counter for the frame being sent now; advances.
  std::uint8_t next() noexcept {
    const std::uint8_t c = next_;
    next_ = static_cast<std::uint8_t>((next_ + 1) & 0x0F);
    return c;
  }
  std::uint8_t peek() const noexcept { return next_; }
  void reset(std::uint8_t first = 0) noexcept { next_ = static_cast<std::uint8_t>(first & 0x0F); }

 private:
  std::uint8_t next_;
};

// --- E2E receiver ------------------------------------------------------------

// Per-class counters of one receiver (monotonic; for telemetry).
struct E2eCounters {
  std::uint64_t crc{0};           // corruption: CRC mismatch
  std::uint64_t dlc{0};           // corruption: DLC != 8
  std::uint64_t reserved{0};      // corruption: reserved bit/byte non-zero
  std::uint64_t repetition{0};    // unintended repetition (rejected)
  std::uint64_t sequence{0};      // incorrect sequence: counter jumps (accepted)
  std::uint64_t lost_frames{0};   // frames skipped by those jumps
  std::uint64_t timeouts{0};      // loss / unacceptable delay: silences > timeout
  std::uint64_t foreign_id{0};    // insertion / masquerade: another ID
  std::uint64_t extended_id{0};   // addressing: a 29-bit ID
  std::uint64_t rtr{0};           // a remote frame
  std::uint64_t fd{0};            // a CAN FD frame
  std::uint64_t accepted{0};      // frames accepted
  std::uint64_t error_frames{0};  // controller error frames handed to the receiver

  static constexpr std::size_t kCount = 13;
  static constexpr std::array<std::string_view, kCount> kNames{
      "crc",        "dlc",         "reserved", "repetition", "sequence", "lost_frames", "timeouts",
      "foreign_id", "extended_id", "rtr",      "fd",         "accepted", "error_frames"};
  // The counters in kNames' order.
  std::array<std::uint64_t, kCount> values() const noexcept {
    return {crc,        dlc,         reserved, repetition, sequence, lost_frames, timeouts,
            foreign_id, extended_id, rtr,      fd,         accepted, error_frames};
  }
  // Frames rejected (everything counted per frame except accepted and sequence).
  std::uint64_t rejected() const noexcept {
    return crc + dlc + reserved + repetition + foreign_id + extended_id + rtr + fd + error_frames;
  }
  friend bool operator==(const E2eCounters&, const E2eCounters&) = default;
};

template <class T>
struct RxResult {
  RxStatus status{RxStatus::crc_mismatch};
  std::uint8_t counter{0};     // the frame's counter (meaningful once the CRC checked out)
  std::uint8_t skipped{0};     // accepted: frames lost just before this one (0 when in sequence)
  bool resynchronised{false};  // accepted with no sequence check: first frame after reset() or a timeout
  std::optional<T> value;      // set exactly when status == accepted
};

struct TimeoutStatus {
  bool timed_out{false};   // no accepted frame for more than timeout_ns (until the next accepted frame)
  bool newly{false};       // this call started the timeout (it was counted now)
  std::int64_t age_ns{0};  // now_ns - time of the last accepted frame (or of reset()); >= 0
};

template <class T>
class E2eReceiver {
 public:
  // `id`: the message's 11-bit ID. `timeout_ns` > 0: the longest acceptable
  // silence (e.g. a few cycle periods of the sender).
  E2eReceiver(std::uint32_t id, std::int64_t timeout_ns) noexcept : id_(id), timeout_ns_(timeout_ns) {}

  // Forget the sequence and start the timeout clock at now_ns (activate()).
  // Counters are kept. Without a reset the clock starts at the first
  // receive()/poll().
  void reset(std::int64_t now_ns) noexcept;

  // Checks one received frame (any frame the driver got; see the header
  // comment). now_ns: CLOCK_MONOTONIC time of reception.
  RxResult<T> receive(const CanFrame& f, std::int64_t now_ns) noexcept;

  // Call once per cycle: reports (and counts, once per silence) a timeout.
  TimeoutStatus poll(std::int64_t now_ns) noexcept;

  const E2eCounters& counters() const noexcept { return counters_; }
  std::uint32_t id() const noexcept { return id_; }
  std::int64_t timeout_ns() const noexcept { return timeout_ns_; }
  // The last accepted value (none before the first accepted frame).
  const std::optional<T>& last_value() const noexcept { return last_value_; }

 private:
  void start_clock(std::int64_t now_ns) noexcept;
  void enter_timeout_if_late(std::int64_t now_ns, bool& newly) noexcept;

  std::uint32_t id_;
  std::int64_t timeout_ns_;
  E2eCounters counters_{};
  std::optional<T> last_value_{};
  std::int64_t last_valid_ns_{0};
  std::uint8_t last_counter_{0};
  bool clock_started_{false};
  bool have_counter_{false};
  bool in_timeout_{false};
};

using LevelSensorReceiver = E2eReceiver<LevelSensorData>;
using PumpStatusReceiver = E2eReceiver<PumpStatusData>;
using PumpCommandReceiver = E2eReceiver<PumpCommandData>;  // the pump's side (simulators, HIL)

extern template class E2eReceiver<LevelSensorData>;
extern template class E2eReceiver<PumpStatusData>;
extern template class E2eReceiver<PumpCommandData>;

// Where a driver with one socket for all RX messages hands a frame: error
// frames to classify_error_frame(); a frame carrying pump_status's ID (in any
// format) to the PumpStatusReceiver; every other frame to the
// LevelSensorReceiver, which counts it (foreign_id, extended_id, ...) unless
// it is a valid LevelSensor frame. So a foreign frame is counted once.
enum class RxRoute : std::uint8_t { error_frame, level_sensor, pump_status };
RxRoute route_rx(const CanFrame& f, const CanIds& ids = kDefaultCanIds) noexcept;

// --- Error frames (linux/can/error.h) ---------------------------------------

namespace err {
// Class bits in an error frame's id.
inline constexpr std::uint32_t kTxTimeout = 0x001;
inline constexpr std::uint32_t kLostArbitration = 0x002;
inline constexpr std::uint32_t kController = 0x004;   // details in data[1]
inline constexpr std::uint32_t kProtocol = 0x008;     // details in data[2], location in data[3]
inline constexpr std::uint32_t kTransceiver = 0x010;  // details in data[4]
inline constexpr std::uint32_t kNoAck = 0x020;
inline constexpr std::uint32_t kBusOff = 0x040;
inline constexpr std::uint32_t kBusError = 0x080;
inline constexpr std::uint32_t kRestarted = 0x100;
inline constexpr std::uint32_t kErrorCounters = 0x200;  // data[6] TX, data[7] RX error counter
// data[1] bits for kController.
inline constexpr std::uint8_t kCtrlRxOverflow = 0x01;
inline constexpr std::uint8_t kCtrlTxOverflow = 0x02;
inline constexpr std::uint8_t kCtrlRxWarning = 0x04;
inline constexpr std::uint8_t kCtrlTxWarning = 0x08;
inline constexpr std::uint8_t kCtrlRxPassive = 0x10;
inline constexpr std::uint8_t kCtrlTxPassive = 0x20;
inline constexpr std::uint8_t kCtrlActive = 0x40;
}  // namespace err

// The controller state an error frame reports, worst first; also
// BusCounters::bus_state, the state a driver last saw.
enum class BusState : std::uint8_t {
  unknown,
  error_active,
  error_warning,
  error_passive,
  bus_off,
};

// The table of the CAN bus states (telemetry's driver.bus_state), in the
// enum's order.
struct BusStateInfo {
  BusState value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr BusStateInfo kBusStates[] = {
    {BusState::unknown, "unknown", "no state known: the frame reports none (e.g. a protocol error only), or no bus"},
    {BusState::error_active, "error_active", "restarted, or back to error active"},
    {BusState::error_warning, "error_warning", "an error counter reached the warning level (96)"},
    {BusState::error_passive, "error_passive", "an error counter reached 128 (RX or TX)"},
    {BusState::bus_off, "bus_off", "TX error counter > 255: the controller left the bus"},
};
static_assert(control::valid_name_table(kBusStates), "one row per BusState, in its order, with unique names");
inline constexpr auto kBusStateNames = control::names_of(kBusStates);

constexpr const char* to_string(BusState s) noexcept { return control::name_of(kBusStates, s); }
constexpr std::optional<BusState> bus_state_from(std::string_view name) noexcept {
  return control::value_named(kBusStates, name);
}

struct ErrorFrameInfo {
  bool is_error_frame{false};  // false: not an error frame, nothing else set
  BusState state{BusState::unknown};
  bool bus_off{false};
  bool restarted{false};
  bool controller{false};  // kController set; the bits below come from data[1]
  bool rx_passive{false};
  bool tx_passive{false};
  bool rx_warning{false};
  bool tx_warning{false};
  bool rx_overflow{false};
  bool tx_overflow{false};
  bool back_to_active{false};
  bool tx_timeout{false};
  bool lost_arbitration{false};
  bool protocol_violation{false};
  bool transceiver{false};
  bool no_ack{false};
  bool bus_error{false};
  bool has_error_counters{false};
  std::uint8_t protocol_type{0};      // data[2] when protocol_violation
  std::uint8_t protocol_location{0};  // data[3] when protocol_violation
  std::uint8_t tx_error_count{0};     // data[6] when has_error_counters
  std::uint8_t rx_error_count{0};     // data[7] when has_error_counters
};

ErrorFrameInfo classify_error_frame(const CanFrame& f) noexcept;

// --- DBC ----------------------------------------------------------------------

// The DBC text describing the three messages with these IDs. For
// kDefaultCanIds it is exactly config/tank.dbc. Allocates (not for the cycle).
std::string generate_dbc(const CanIds& ids = kDefaultCanIds);

}  // namespace tank::drivers::can
