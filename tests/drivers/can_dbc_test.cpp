// The rig's CAN database: the DBC text byte-identical to config/tank.dbc,
// and decoded by canmatrix to the values the C++ codec gives.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "can_test_support.hpp"
#include "tank/drivers/can_protocol.hpp"

namespace {

using namespace tank::drivers::can;
using namespace tank::drivers::can::test;

// -------------------------------------------------------------------------------------
// DBC
// -------------------------------------------------------------------------------------

const std::filesystem::path kDbcPath = std::filesystem::path(TANK_SOURCE_DIR) / "config" / "tank.dbc";

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CanDbc, GeneratedTextIsConfigTankDbcByteForByte) {
  ASSERT_TRUE(std::filesystem::exists(kDbcPath)) << kDbcPath;
  const std::string file = read_file(kDbcPath);
  const std::string generated = generate_dbc(kDefaultCanIds);
  EXPECT_EQ(generated.size(), file.size());
  if (generated != file) {
    std::size_t i = 0;
    while (i < generated.size() && i < file.size() && generated[i] == file[i]) ++i;
    ADD_FAILURE() << "config/tank.dbc differs from generate_dbc() at byte " << i
                  << ":\n  file:      " << file.substr(i, 60) << "\n  generated: " << generated.substr(i, 60);
  }
  EXPECT_EQ(generate_dbc(), generated);
}

TEST(CanDbc, StatesTheProtocolVersionAndEveryDataId) {
  const std::string s = generate_dbc(kDefaultCanIds);
  EXPECT_EQ(s.rfind("VERSION \"tankd 2\"\n", 0), 0U) << "the protocol version first";
  for (const char* id : {"LevelSensor 0x5401", "PumpCommand 0x5402", "PumpStatus 0x5403"}) {
    EXPECT_NE(s.find(id), std::string::npos) << id;
  }
  EXPECT_NE(s.find(" SG_ PumpStatus_Timeout_ms : 40|8@1+ (10,0) [0|2550] \"ms\" TANKD\n"), std::string::npos);
}

TEST(CanDbc, GeneratedTextUsesTheGivenIds) {
  const std::string s = generate_dbc(CanIds{0x100, 0x7FF, 0x001});
  EXPECT_NE(s.find("BO_ 256 LevelSensor: 8 LEVEL_SENSOR\n"), std::string::npos);
  EXPECT_NE(s.find("BO_ 2047 PumpCommand: 8 TANKD\n"), std::string::npos);
  EXPECT_NE(s.find("BO_ 1 PumpStatus: 8 PUMP\n"), std::string::npos);
  EXPECT_NE(s.find("VAL_ 2047 Pump_Mode 0 \"Nominal\" 1 \"FTC\" 2 \"ActiveFTC\" ;\n"), std::string::npos);
  EXPECT_EQ(s.find(" 272 "), std::string::npos);
  EXPECT_EQ(s.find(" 528 "), std::string::npos);
  EXPECT_EQ(s.find(" 529 "), std::string::npos);
}

// Loads the DBC with canmatrix; for every "id:hex" argument decodes the frame
// (prints each signal's raw and physical value) and encodes the decoded raw
// values again (prints the bytes).
constexpr const char* kCanmatrixCheck = R"PY(
import sys
try:
    import canmatrix
    import canmatrix.formats
except Exception as e:
    print("\nERROR import canmatrix failed (apt-get install python3-canmatrix): %r" % (e,))
    sys.exit(2)
print("")
try:
    db = canmatrix.formats.loadp_flat(sys.argv[1])
    print("FRAMES %d" % len(db.frames))
    for arg in sys.argv[2:]:
        fid, data = arg.split(":")
        fid = int(fid)
        frame = db.frame_by_id(canmatrix.ArbitrationId(fid))
        if frame is None:
            print("ERROR no frame %d" % fid)
            sys.exit(3)
        decoded = frame.decode(bytearray.fromhex(data))
        for name, sig in decoded.items():
            print("SIG %d %s %s %s %s" % (fid, data, name, sig.raw_value, sig.phys_value))
        raw = dict((name, sig.raw_value) for name, sig in decoded.items())
        print("ENC %d %s %s" % (fid, data, bytes(frame.encode(raw)).hex()))
    print("DONE")
except Exception as e:
    import traceback
    print("ERROR " + repr(e))
    traceback.print_exc(file=sys.stdout)
    sys.exit(4)
)PY";

struct PythonRun {
  int exit_code{-1};
  std::string output;
};

PythonRun run_python(const std::string& script, const std::vector<std::string>& args) {
  char tmpl[] = "/tmp/tank_can_dbc_check_XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) return {};
  const std::string script_path = tmpl;
  if (write(fd, script.data(), script.size()) != static_cast<ssize_t>(script.size())) {
    close(fd);
    return {};
  }
  close(fd);
  std::string cmd = "/usr/bin/python3 '" + script_path + "'";
  for (const std::string& a : args) cmd += " '" + a + "'";
  cmd += " 2>&1";
  PythonRun r;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
    const int status = pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::filesystem::remove(script_path);
  return r;
}

TEST(CanDbc, CanmatrixDecodesCxxEncodedFramesToTheSameValuesAndEncodesTheSameBytes) {
  ASSERT_TRUE(std::filesystem::exists(kDbcPath)) << kDbcPath;
  struct Expected {
    CanFrame frame;
    std::map<std::string, std::uint64_t> raw;  // signal -> raw value the C++ decoder gives
    double level_m{std::nan("")};              // LevelSensor only
  };
  std::vector<Expected> cases;
  for (double m : {0.0, 1e-6, 0.305419896, 0.5, 1.25, 4294.967295}) {
    for (std::uint8_t counter : {0, 7, 15}) {
      const EncodedFrame e = encode_level_sensor(m, counter != 7, counter);
      const auto d = decode_level_sensor(e.frame);
      cases.push_back({e.frame,
                       {{"Level_um", d.data.level_um},
                        {"Level_Valid", d.data.valid ? 1U : 0U},
                        {"Level_Counter", d.counter},
                        {"Level_Crc", e.frame.data[7]}},
                       d.data.level_m()});
    }
  }
  for (int bits = 0; bits < 8; ++bits) {
    const EncodedFrame e = encode_pump_command(1e-9 * (0x89ABCDEF >> bits), (bits & 1) != 0,
                                               (bits & 2) != 0 ? PumpMode::ftc : PumpMode::nominal, (bits & 4) != 0,
                                               static_cast<std::uint8_t>(bits * 2));
    const auto d = decode_pump_command(e.frame);
    cases.push_back({e.frame,
                     {{"Pump_Flow_uLps", d.data.flow_ul_s},
                      {"Pump_Enable", d.data.enable ? 1U : 0U},
                      {"Pump_Mode", static_cast<std::uint64_t>(d.data.mode)},
                      {"Pump_SafeState", d.data.safe_state ? 1U : 0U},
                      {"Pump_Counter", d.counter},
                      {"Pump_Crc", e.frame.data[7]}}});
  }
  for (std::uint8_t faults : {0x00, 0x01, 0x80, 0xFF}) {
    const EncodedFrame e = encode_pump_status(2.5e-4, faults, faults & 0x0F, kDefaultCanIds.pump_status,
                                              static_cast<std::uint8_t>(faults ^ 0x19));
    const auto d = decode_pump_status(e.frame);
    cases.push_back({e.frame,
                     {{"PumpStatus_Flow_uLps", d.data.delivered_ul_s},
                      {"PumpStatus_Faults", d.data.faults},
                      {"PumpStatus_Timeout_ms", d.data.command_timeout_10ms},
                      {"PumpStatus_Counter", d.counter},
                      {"PumpStatus_Crc", e.frame.data[7]}}});
  }
  std::vector<std::string> args{kDbcPath.string()};
  for (const Expected& c : cases) args.push_back(std::to_string(c.frame.id) + ":" + hex(c.frame));

  const PythonRun run = run_python(kCanmatrixCheck, args);
  ASSERT_EQ(run.exit_code, 0) << "the canmatrix check failed:\n" << run.output;

  // key "id:hex" -> signal -> (raw, phys); and -> re-encoded hex
  std::map<std::string, std::map<std::string, std::pair<std::string, std::string>>> sigs;
  std::map<std::string, std::string> encoded;
  std::istringstream lines(run.output);
  std::string line;
  bool done = false;
  int frames = -1;
  while (std::getline(lines, line)) {
    std::istringstream w(line);
    std::string tag, id, data;
    w >> tag;
    if (tag == "SIG") {
      std::string name, raw, phys;
      w >> id >> data >> name >> raw >> phys;
      sigs[id + ":" + data][name] = {raw, phys};
    } else if (tag == "ENC") {
      std::string bytes;
      w >> id >> data >> bytes;
      encoded[id + ":" + data] = bytes;
    } else if (tag == "FRAMES") {
      w >> frames;
    } else if (tag == "DONE") {
      done = true;
    }
  }
  ASSERT_TRUE(done) << run.output;
  EXPECT_EQ(frames, 3);
  for (const Expected& c : cases) {
    const std::string key = std::to_string(c.frame.id) + ":" + hex(c.frame);
    SCOPED_TRACE(key);
    ASSERT_EQ(sigs.count(key), 1U) << run.output;
    const auto& got = sigs.at(key);
    EXPECT_EQ(got.size(), c.raw.size()) << "the DBC has other signals than the C++ codec";
    for (const auto& [name, raw] : c.raw) {
      ASSERT_EQ(got.count(name), 1U) << "signal " << name << " missing";
      EXPECT_EQ(got.at(name).first, std::to_string(raw)) << name;
      // Factor 1, offset 0: the physical value is the raw value (um, uL/s, flags);
      // the pump's timeout alone is in units of kPumpTimeoutUnitMs.
      const double factor = name == "PumpStatus_Timeout_ms" ? double{kPumpTimeoutUnitMs} : 1.0;
      EXPECT_EQ(std::stod(got.at(name).second), factor * static_cast<double>(raw)) << name;
    }
    if (!std::isnan(c.level_m)) {
      const double canmatrix_level_m = std::stod(got.at("Level_um").second) / 1e6;
      EXPECT_DOUBLE_EQ(canmatrix_level_m, c.level_m);
    }
    EXPECT_EQ(encoded[key], hex(c.frame)) << "canmatrix encodes other bytes than the C++ encoder";
  }
}

}  // namespace
