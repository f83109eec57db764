#include "tank/drivers/can_protocol.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace tank::drivers::can {

namespace {

constexpr std::size_t kCrcByte = 7;
constexpr std::size_t kCounterByte = 6;
constexpr std::size_t kFlagsByte = 4;
constexpr std::size_t kReservedByte = 5;
constexpr std::uint8_t kCounterMask = 0x0F;

constexpr std::array<std::uint8_t, 256> make_crc_table() {
  std::array<std::uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned c = i;
    for (int b = 0; b < 8; ++b) c = (c & 0x80U) != 0 ? ((c << 1) ^ 0x1DU) & 0xFFU : (c << 1) & 0xFFU;
    t[i] = static_cast<std::uint8_t>(c);
  }
  return t;
}
constexpr std::array<std::uint8_t, 256> kCrcTable = make_crc_table();

void put_u32(CanFrame& f, std::uint32_t v) noexcept {
  for (std::size_t i = 0; i < 4; ++i) f.data[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

std::uint32_t get_u32(const CanFrame& f) noexcept {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(f.data[i]) << (8 * i);
  return v;
}

// Bytes 0-3 and byte 4 set by the caller: adds counter and CRC.
// Byte 5 is left as set (0 but for PumpStatus's timeout).
CanFrame finish(CanFrame f, MessageType t, std::uint32_t id, std::uint8_t counter) noexcept {
  f.id = id;
  f.extended = f.rtr = f.fd = f.error = false;
  f.dlc = kFrameDlc;
  f.data[kCounterByte] = static_cast<std::uint8_t>(counter & kCounterMask);
  f.data[kCrcByte] = frame_crc(f, t);
  return f;
}

Quantized quantize(double value, double scale) noexcept {
  if (std::isnan(value)) return {0, Conversion::not_a_number};
  const double r = std::round(value * scale);
  if (r < 0.0) return {0, Conversion::saturated_low};
  constexpr double kMax = static_cast<double>(std::numeric_limits<std::uint32_t>::max());
  if (r > kMax) return {std::numeric_limits<std::uint32_t>::max(), Conversion::saturated_high};
  return {static_cast<std::uint32_t>(r), Conversion::ok};
}

// The checks every message shares; `flags_reserved_mask`: byte 4 bits that
// must be 0; `byte5_reserved`: byte 5 must be 0. Fills counter. accepted = go
// on with the message's own fields.
RxStatus check_frame(const CanFrame& f, MessageType t, std::uint32_t id, std::uint8_t flags_reserved_mask,
                     bool byte5_reserved, std::uint8_t& counter) noexcept {
  if (f.error) return RxStatus::error_frame;
  if (f.extended) return RxStatus::extended_id;
  if (f.rtr) return RxStatus::rtr;
  if (f.fd) return RxStatus::fd;
  if (f.id != id) return RxStatus::foreign_id;
  if (f.dlc != kFrameDlc) return RxStatus::wrong_dlc;
  if (frame_crc(f, t) != f.data[kCrcByte]) return RxStatus::crc_mismatch;
  counter = static_cast<std::uint8_t>(f.data[kCounterByte] & kCounterMask);
  if ((f.data[kFlagsByte] & flags_reserved_mask) != 0 || (byte5_reserved && f.data[kReservedByte] != 0) ||
      (f.data[kCounterByte] & 0xF0) != 0)
    return RxStatus::reserved_nonzero;
  return RxStatus::accepted;
}

template <class T>
Decoded<T> decode_as(const CanFrame& f, std::uint32_t id) noexcept;

template <>
Decoded<LevelSensorData> decode_as<LevelSensorData>(const CanFrame& f, std::uint32_t id) noexcept {
  return decode_level_sensor(f, id);
}
template <>
Decoded<PumpStatusData> decode_as<PumpStatusData>(const CanFrame& f, std::uint32_t id) noexcept {
  return decode_pump_status(f, id);
}
template <>
Decoded<PumpCommandData> decode_as<PumpCommandData>(const CanFrame& f, std::uint32_t id) noexcept {
  return decode_pump_command(f, id);
}

}  // namespace

bool valid_ids(const CanIds& ids) noexcept {
  return ids.level_sensor <= kStandardIdMax && ids.pump_command <= kStandardIdMax &&
         ids.pump_status <= kStandardIdMax && ids.level_sensor != ids.pump_command &&
         ids.level_sensor != ids.pump_status && ids.pump_command != ids.pump_status;
}

std::uint8_t crc8_j1850(const std::uint8_t* p, std::size_t n) noexcept {
  std::uint8_t c = 0xFF;
  for (std::size_t i = 0; i < n; ++i) c = kCrcTable[static_cast<std::uint8_t>(c ^ p[i])];
  return static_cast<std::uint8_t>(c ^ 0xFF);
}

std::uint8_t crc8_j1850_with_data_id(std::uint16_t data_id, const std::uint8_t* p, std::size_t n) noexcept {
  std::uint8_t c = 0xFF;
  c = kCrcTable[static_cast<std::uint8_t>(c ^ (data_id & 0xFF))];
  c = kCrcTable[static_cast<std::uint8_t>(c ^ (data_id >> 8))];
  for (std::size_t i = 0; i < n; ++i) c = kCrcTable[static_cast<std::uint8_t>(c ^ p[i])];
  return static_cast<std::uint8_t>(c ^ 0xFF);
}

std::uint8_t frame_crc(const CanFrame& f, MessageType t) noexcept {
  return crc8_j1850_with_data_id(data_id_of(t), f.data.data(), kCrcByte);
}

Quantized level_m_to_um(double level_m) noexcept { return quantize(level_m, kMicrometresPerMetre); }
Quantized flow_m3_s_to_ul_s(double flow_m3_s) noexcept { return quantize(flow_m3_s, kMicrolitresPerCubicMetre); }
double um_to_m(std::uint32_t um) noexcept { return static_cast<double>(um) / kMicrometresPerMetre; }
double ul_s_to_m3_s(std::uint32_t ul_s) noexcept { return static_cast<double>(ul_s) / kMicrolitresPerCubicMetre; }

CanFrame encode(const LevelSensorData& d, std::uint8_t counter, std::uint32_t id) noexcept {
  CanFrame f;
  put_u32(f, d.level_um);
  f.data[kFlagsByte] = d.valid ? 0x01 : 0x00;
  return finish(f, MessageType::level_sensor, id, counter);
}

CanFrame encode(const PumpCommandData& d, std::uint8_t counter, std::uint32_t id) noexcept {
  CanFrame f;
  put_u32(f, d.flow_ul_s);
  const auto mode = static_cast<std::uint8_t>(static_cast<std::uint8_t>(d.mode) & 0x03);
  f.data[kFlagsByte] = static_cast<std::uint8_t>((d.enable ? 0x01 : 0x00) | (mode << 1) | (d.safe_state ? 0x08 : 0x00));
  return finish(f, MessageType::pump_command, id, counter);
}

CanFrame encode(const PumpStatusData& d, std::uint8_t counter, std::uint32_t id) noexcept {
  CanFrame f;
  put_u32(f, d.delivered_ul_s);
  f.data[kFlagsByte] = d.faults;
  f.data[kReservedByte] = d.command_timeout_10ms;
  return finish(f, MessageType::pump_status, id, counter);
}

EncodedFrame encode_level_sensor(double level_m, bool valid, std::uint8_t counter, std::uint32_t id) noexcept {
  const Quantized q = level_m_to_um(level_m);
  return {encode(LevelSensorData{q.value, valid}, counter, id), q.conversion};
}

EncodedFrame encode_pump_command(double flow_m3_s, bool enable, PumpMode mode, bool safe_state, std::uint8_t counter,
                                 std::uint32_t id) noexcept {
  const Quantized q = flow_m3_s_to_ul_s(flow_m3_s);
  return {encode(PumpCommandData{q.value, enable, mode, safe_state}, counter, id), q.conversion};
}

EncodedFrame encode_pump_status(double delivered_m3_s, std::uint8_t faults, std::uint8_t counter, std::uint32_t id,
                                std::uint8_t command_timeout_10ms) noexcept {
  const Quantized q = flow_m3_s_to_ul_s(delivered_m3_s);
  return {encode(PumpStatusData{q.value, faults, command_timeout_10ms}, counter, id), q.conversion};
}

const char* to_string(RxStatus s) noexcept {
  switch (s) {
    case RxStatus::accepted: return "accepted";
    case RxStatus::crc_mismatch: return "crc_mismatch";
    case RxStatus::wrong_dlc: return "wrong_dlc";
    case RxStatus::reserved_nonzero: return "reserved_nonzero";
    case RxStatus::repetition: return "repetition";
    case RxStatus::foreign_id: return "foreign_id";
    case RxStatus::extended_id: return "extended_id";
    case RxStatus::rtr: return "rtr";
    case RxStatus::fd: return "fd";
    case RxStatus::error_frame: return "error_frame";
  }
  return "unknown";
}

Decoded<LevelSensorData> decode_level_sensor(const CanFrame& f, std::uint32_t id) noexcept {
  Decoded<LevelSensorData> d;
  d.status = check_frame(f, MessageType::level_sensor, id, 0xFE, true, d.counter);
  if (d.status == RxStatus::accepted) d.data = {get_u32(f), (f.data[kFlagsByte] & 0x01) != 0};
  return d;
}

Decoded<PumpCommandData> decode_pump_command(const CanFrame& f, std::uint32_t id) noexcept {
  Decoded<PumpCommandData> d;
  d.status = check_frame(f, MessageType::pump_command, id, 0xF0, true, d.counter);
  if (d.status != RxStatus::accepted) return d;
  const std::uint8_t b = f.data[kFlagsByte];
  const auto mode = static_cast<std::uint8_t>((b >> 1) & 0x03);
  if (mode >= std::size(kPumpModes)) {  // a value no law reports: reserved
    d.status = RxStatus::reserved_nonzero;
    return d;
  }
  d.data = {get_u32(f), (b & 0x01) != 0, static_cast<PumpMode>(mode), (b & 0x08) != 0};
  return d;
}

Decoded<PumpStatusData> decode_pump_status(const CanFrame& f, std::uint32_t id) noexcept {
  Decoded<PumpStatusData> d;
  d.status = check_frame(f, MessageType::pump_status, id, 0x00, false, d.counter);
  if (d.status == RxStatus::accepted) d.data = {get_u32(f), f.data[kFlagsByte], f.data[kReservedByte]};
  return d;
}

// --- E2eReceiver ---------------------------------------------------------------

template <class T>
void E2eReceiver<T>::reset(std::int64_t now_ns) noexcept {
  clock_started_ = true;
  last_valid_ns_ = now_ns;
  have_counter_ = false;
  in_timeout_ = false;
}

template <class T>
void E2eReceiver<T>::start_clock(std::int64_t now_ns) noexcept {
  if (!clock_started_) {
    clock_started_ = true;
    last_valid_ns_ = now_ns;
  }
}

template <class T>
void E2eReceiver<T>::enter_timeout_if_late(std::int64_t now_ns, bool& newly) noexcept {
  newly = false;
  if (!in_timeout_ && now_ns - last_valid_ns_ > timeout_ns_) {
    in_timeout_ = true;
    newly = true;
    ++counters_.timeouts;
  }
}

template <class T>
TimeoutStatus E2eReceiver<T>::poll(std::int64_t now_ns) noexcept {
  start_clock(now_ns);
  TimeoutStatus s;
  enter_timeout_if_late(now_ns, s.newly);
  s.timed_out = in_timeout_;
  s.age_ns = now_ns > last_valid_ns_ ? now_ns - last_valid_ns_ : 0;
  return s;
}

template <class T>
RxResult<T> E2eReceiver<T>::receive(const CanFrame& f, std::int64_t now_ns) noexcept {
  start_clock(now_ns);
  bool newly = false;
  enter_timeout_if_late(now_ns, newly);

  RxResult<T> r;
  const Decoded<T> d = decode_as<T>(f, id_);
  r.status = d.status;
  r.counter = d.counter;
  switch (d.status) {
    case RxStatus::accepted: break;
    case RxStatus::crc_mismatch: ++counters_.crc; return r;
    case RxStatus::wrong_dlc: ++counters_.dlc; return r;
    case RxStatus::reserved_nonzero: ++counters_.reserved; return r;
    case RxStatus::repetition: ++counters_.repetition; return r;
    case RxStatus::foreign_id: ++counters_.foreign_id; return r;
    case RxStatus::extended_id: ++counters_.extended_id; return r;
    case RxStatus::rtr: ++counters_.rtr; return r;
    case RxStatus::fd: ++counters_.fd; return r;
    case RxStatus::error_frame: ++counters_.error_frames; return r;
  }

  const auto delta = static_cast<std::uint8_t>((d.counter - last_counter_) & kCounterMask);
  if (have_counter_ && delta == 0) {
    r.status = RxStatus::repetition;
    ++counters_.repetition;
    return r;
  }
  r.resynchronised = !have_counter_ || in_timeout_;
  if (!r.resynchronised && delta != 1) {
    r.skipped = static_cast<std::uint8_t>(delta - 1);
    ++counters_.sequence;
    counters_.lost_frames += r.skipped;
  }
  have_counter_ = true;
  last_counter_ = d.counter;
  last_valid_ns_ = now_ns;
  in_timeout_ = false;
  ++counters_.accepted;
  last_value_ = d.data;
  r.value = d.data;
  return r;
}

template class E2eReceiver<LevelSensorData>;
template class E2eReceiver<PumpStatusData>;
template class E2eReceiver<PumpCommandData>;

RxRoute route_rx(const CanFrame& f, const CanIds& ids) noexcept {
  if (f.error) return RxRoute::error_frame;
  if (f.id == ids.pump_status) return RxRoute::pump_status;
  return RxRoute::level_sensor;
}

// --- Error frames ----------------------------------------------------------------

ErrorFrameInfo classify_error_frame(const CanFrame& f) noexcept {
  ErrorFrameInfo e;
  if (!f.error) return e;
  e.is_error_frame = true;
  const std::uint32_t c = f.id;
  e.tx_timeout = (c & err::kTxTimeout) != 0;
  e.lost_arbitration = (c & err::kLostArbitration) != 0;
  e.controller = (c & err::kController) != 0;
  e.protocol_violation = (c & err::kProtocol) != 0;
  e.transceiver = (c & err::kTransceiver) != 0;
  e.no_ack = (c & err::kNoAck) != 0;
  e.bus_off = (c & err::kBusOff) != 0;
  e.bus_error = (c & err::kBusError) != 0;
  e.restarted = (c & err::kRestarted) != 0;
  e.has_error_counters = (c & err::kErrorCounters) != 0;
  if (e.controller) {
    const std::uint8_t b = f.data[1];
    e.rx_overflow = (b & err::kCtrlRxOverflow) != 0;
    e.tx_overflow = (b & err::kCtrlTxOverflow) != 0;
    e.rx_warning = (b & err::kCtrlRxWarning) != 0;
    e.tx_warning = (b & err::kCtrlTxWarning) != 0;
    e.rx_passive = (b & err::kCtrlRxPassive) != 0;
    e.tx_passive = (b & err::kCtrlTxPassive) != 0;
    e.back_to_active = (b & err::kCtrlActive) != 0;
  }
  if (e.protocol_violation) {
    e.protocol_type = f.data[2];
    e.protocol_location = f.data[3];
  }
  if (e.has_error_counters) {
    e.tx_error_count = f.data[6];
    e.rx_error_count = f.data[7];
  }
  if (e.bus_off) {
    e.state = BusState::bus_off;
  } else if (e.rx_passive || e.tx_passive) {
    e.state = BusState::error_passive;
  } else if (e.rx_warning || e.tx_warning) {
    e.state = BusState::error_warning;
  } else if (e.restarted || e.back_to_active) {
    e.state = BusState::error_active;
  }
  return e;
}

// --- DBC ---------------------------------------------------------------------------

std::string generate_dbc(const CanIds& ids) {
  const std::string ls = std::to_string(ids.level_sensor);
  const std::string pc = std::to_string(ids.pump_command);
  const std::string ps = std::to_string(ids.pump_status);
  std::string s;
  s.reserve(4096);
  s += "VERSION \"tankd " + std::to_string(kProtocolVersion) + "\"\n";
  s += "\n"
       "\n"
       "NS_ :\n"
       "\tNS_DESC_\n"
       "\tCM_\n"
       "\tBA_DEF_\n"
       "\tBA_\n"
       "\tVAL_\n"
       "\tBA_DEF_DEF_\n"
       "\tVAL_TABLE_\n"
       "\tSIG_VALTYPE_\n"
       "\tBO_TX_BU_\n"
       "\n"
       "BS_:\n"
       "\n"
       "BU_: TANKD LEVEL_SENSOR PUMP\n"
       "\n"
       "\n";
  s += "BO_ " + ls + " LevelSensor: 8 LEVEL_SENSOR\n";
  s += " SG_ Level_um : 0|32@1+ (1,0) [0|4294967295] \"um\" TANKD\n"
       " SG_ Level_Valid : 32|1@1+ (1,0) [0|1] \"\" TANKD\n"
       " SG_ Level_Counter : 48|4@1+ (1,0) [0|15] \"\" TANKD\n"
       " SG_ Level_Crc : 56|8@1+ (1,0) [0|255] \"\" TANKD\n"
       "\n";
  s += "BO_ " + pc + " PumpCommand: 8 TANKD\n";
  s += " SG_ Pump_Flow_uLps : 0|32@1+ (1,0) [0|4294967295] \"uL/s\" PUMP\n"
       " SG_ Pump_Enable : 32|1@1+ (1,0) [0|1] \"\" PUMP\n"
       " SG_ Pump_Mode : 33|2@1+ (1,0) [0|" + std::to_string(std::size(kPumpModes) - 1) + "] \"\" PUMP\n"
       " SG_ Pump_SafeState : 35|1@1+ (1,0) [0|1] \"\" PUMP\n"
       " SG_ Pump_Counter : 48|4@1+ (1,0) [0|15] \"\" PUMP\n"
       " SG_ Pump_Crc : 56|8@1+ (1,0) [0|255] \"\" PUMP\n"
       "\n";
  s += "BO_ " + ps + " PumpStatus: 8 PUMP\n";
  s += " SG_ PumpStatus_Flow_uLps : 0|32@1+ (1,0) [0|4294967295] \"uL/s\" TANKD\n"
       " SG_ PumpStatus_Faults : 32|8@1+ (1,0) [0|255] \"\" TANKD\n"
       " SG_ PumpStatus_Timeout_ms : 40|8@1+ (10,0) [0|2550] \"ms\" TANKD\n"
       " SG_ PumpStatus_Counter : 48|4@1+ (1,0) [0|15] \"\" TANKD\n"
       " SG_ PumpStatus_Crc : 56|8@1+ (1,0) [0|255] \"\" TANKD\n"
       "\n"
       "\n";
  s += "CM_ \"tankd water tank rig. Classic CAN, 11-bit IDs, DLC 8, little-endian (Intel). "
       "Byte 6 high nibble, byte 5 (but in PumpStatus) and unlisted bits of byte 4 are reserved and 0. "
       "E2E: the counter advances by 1 mod 16 per frame, the CRC is CRC-8/SAE-J1850 "
       "(poly 0x1D, init 0xFF, xorout 0xFF, not reflected) over the message's 16-bit data ID "
       "(low byte first) and then bytes 0-6; data IDs";
  for (const auto& m : kMessages) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%04X", static_cast<unsigned>(m.data_id));
    s += ' ';
    s += m.frame;
    s += ' ';
    s += hex;
  }
  s += ". Generated by tank::drivers::can::generate_dbc().\";\n";
  s += "CM_ BO_ " + ls + " \"Tank level, sensor to tankd.\";\n";
  s += "CM_ SG_ " + ls + " Level_um \"Level in micrometres (metres = Level_um / 1e6).\";\n";
  s += "CM_ SG_ " + ls + " Level_Valid \"Measurement valid (status bit 0).\";\n";
  s += "CM_ SG_ " + ls + " Level_Counter \"Rolling counter 0-15.\";\n";
  s += "CM_ SG_ " + ls + " Level_Crc \"CRC-8/SAE-J1850 over the data ID and bytes 0-6.\";\n";
  s += "CM_ BO_ " + pc + " \"Pump command, tankd to pump.\";\n";
  s += "CM_ SG_ " + pc + " Pump_Flow_uLps \"Commanded flow in microlitres per second (m3/s = value / 1e9).\";\n";
  s += "CM_ SG_ " + pc + " Pump_Enable \"Pump enabled.\";\n";
  s += "CM_ SG_ " + pc + " Pump_Mode \"Control law that computed the flow; 3 reserved.\";\n";
  s += "CM_ SG_ " + pc + " Pump_SafeState \"tankd is in its safe state.\";\n";
  s += "CM_ SG_ " + pc + " Pump_Counter \"Rolling counter 0-15.\";\n";
  s += "CM_ SG_ " + pc + " Pump_Crc \"CRC-8/SAE-J1850 over the data ID and bytes 0-6.\";\n";
  s += "CM_ BO_ " + ps + " \"Pump status, pump to tankd (optional).\";\n";
  s += "CM_ SG_ " + ps + " PumpStatus_Flow_uLps \"Delivered flow in microlitres per second (m3/s = value / 1e9).\";\n";
  s += "CM_ SG_ " + ps + " PumpStatus_Faults \"The pump's own fault bits (bit 0: overtemperature on tank-plant).\";\n";
  s += "CM_ SG_ " + ps + " PumpStatus_Timeout_ms \"The pump's command timeout (flow 0 after so long without a valid "
       "PumpCommand); 0: not reported.\";\n";
  s += "CM_ SG_ " + ps + " PumpStatus_Counter \"Rolling counter 0-15.\";\n";
  s += "CM_ SG_ " + ps + " PumpStatus_Crc \"CRC-8/SAE-J1850 over the data ID and bytes 0-6.\";\n";
  s += "BA_DEF_  \"BusType\" STRING ;\n"
       "BA_DEF_DEF_  \"BusType\" \"CAN\";\n"
       "BA_ \"BusType\" \"CAN\";\n";
  s += "VAL_ " + ls + " Level_Valid 0 \"Invalid\" 1 \"Valid\" ;\n";
  s += "VAL_ " + pc + " Pump_Enable 0 \"Disabled\" 1 \"Enabled\" ;\n";
  s += "VAL_ " + pc + " Pump_Mode";
  for (const auto& m : kPumpModes) {
    // Appended piece by piece: GCC 12's -Wrestrict misreads `" " + std::to_string(...)` at -O2 as an overlapping copy.
    s += ' ';
    s += std::to_string(static_cast<unsigned>(m.value));
    s += " \"";
    s += m.dbc_label;
    s += '"';
  }
  s += " ;\n";
  s += "VAL_ " + pc + " Pump_SafeState 0 \"Normal\" 1 \"SafeState\" ;\n";
  return s;
}

}  // namespace tank::drivers::can
