// Config documents: parse_config on the bytes as they are, then load_config
// on the same bytes as a file. An input that starts with a NUL byte (never
// JSON) is instead a list of edits of a complete, valid config, so that most
// inputs reach validation with extreme values rather than stop at a syntax
// error: 10-byte records [key][kind][8 value bytes], see apply_edit(). Checks: only ConfigError escapes; an accepted
// config is valid (check_accepted_config) and survives a dump/parse round
// trip unchanged; a rejection names a key path in every problem; the file
// path gives the same result as the text.
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include "config_checks.hpp"
#include "fuzz_targets.hpp"

namespace tank::fuzz {

namespace {

constexpr std::string_view kOrigin = "tankd.json";

struct Outcome {
  std::optional<nlohmann::json> config;  // accepted: config_to_json of it
  std::vector<std::string> problems;     // rejected
};

Outcome parse(std::string_view text, std::string_view origin) {
  try {
    const config::Config c = config::parse_config(text, origin);
    check_accepted_config(c);
    return {config_to_json(c), {}};
  } catch (const config::ConfigError& e) {
    std::vector<std::string> heads = root_keys(text);
    heads.emplace_back(origin);
    for (const auto& s : config_sections()) heads.push_back(s);
    check_rejection(e, heads);
    return {std::nullopt, e.problems()};
  }
}

// The input as a file, for load_config: a memfd named by /proc/self/fd.
class InputFile {
 public:
  InputFile() : fd_(::memfd_create("tankd-fuzz-config", MFD_CLOEXEC)) {
    FUZZ_CHECK(fd_ >= 0, "memfd_create failed");
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  const std::string& write(std::string_view text) {
    FUZZ_CHECK(::ftruncate(fd_, 0) == 0, "ftruncate failed");
    FUZZ_CHECK(::pwrite(fd_, text.data(), text.size(), 0) == static_cast<ssize_t>(text.size()), "pwrite failed");
    return path_;
  }

 private:
  int fd_;
  std::string path_;
};

// Every key of a config, as JSON pointers.
const std::vector<nlohmann::json::json_pointer>& key_pointers() {
  static const std::vector<nlohmann::json::json_pointer> keys = [] {
    std::vector<nlohmann::json::json_pointer> k;
    config::Config c;
    c.commands.allowed_gids = std::vector<std::uint32_t>{100};
    const nlohmann::json flat = config_to_json(c).flatten();
    for (auto it = flat.begin(); it != flat.end(); ++it) k.emplace_back(it.key());
    for (const char* extra : {"/model", "/control", "/sim", "/loop", "/safety", "/driver", "/driver/socketcan",
                              "/telemetry", "/plant", "/sim/unknown_key", "/model/inlet_gain_coeffs/3"}) {
      k.emplace_back(extra);
    }
    return k;
  }();
  return keys;
}

// Values near the bounds the loader checks.
constexpr double kEdges[] = {0.0,  -0.0, 1e-300, 5e-324, 1e-9,  1e-5,         0.001,        0.05,       0.1,       0.5,
                             0.55, 0.6,  1.0,    2.0,    10.0,  60.0,         99.0,         100,        1000,      1023,
                             2047, 4096, 60000,  1.0e7,  1e308, 4294967294.0, 4294967295.0, 67108864.0, 67108865.0};

void apply_edit(nlohmann::json& doc, const std::uint8_t* r) {
  const auto& keys = key_pointers();
  const auto& key = keys[r[0] % keys.size()];
  const std::uint8_t kind = r[1] % 9;
  const bool negative = (r[1] & 0x80) != 0;
  std::uint64_t bits = 0;
  std::memcpy(&bits, r + 2, sizeof bits);
  nlohmann::json value;
  switch (kind) {
    case 0: {  // any finite double (JSON has no NaN or infinity)
      double d = 0.0;
      std::memcpy(&d, &bits, sizeof d);
      value = std::isfinite(d) ? d : (negative ? -1e308 : 1e308);
      break;
    }
    case 1: value = static_cast<std::int64_t>(bits); break;
    case 2: value = bits; break;
    case 3: {
      const double e = kEdges[r[2] % std::size(kEdges)] * (1.0 + (static_cast<std::int8_t>(r[3]) * 1e-3));
      value = negative ? -e : e;
      break;
    }
    case 4: value = (bits & 1) != 0; break;
    case 5: value = std::string(reinterpret_cast<const char*>(r + 2), r[2] % 9); break;
    case 6: value = nullptr; break;
    case 7:
      value = nlohmann::json::array({static_cast<double>(static_cast<std::int8_t>(r[2])),
                                     static_cast<double>(static_cast<std::int16_t>(bits >> 8)) * 0.01,
                                     kEdges[r[9] % std::size(kEdges)]});
      break;
    case 8: value = nlohmann::json::object(); break;
  }
  try {
    if (kind == 6 && (r[2] & 1) != 0) {
      doc[key.parent_pointer()].erase(key.back());  // the key removed instead
    } else {
      doc[key] = std::move(value);
    }
  } catch (const nlohmann::json::exception&) {
    // A parent replaced by a scalar earlier: nothing to edit.
  }
}

}  // namespace

int config_one_input(const std::uint8_t* data, std::size_t size) {
  std::string edited;
  if (size > 0 && data[0] == 0) {
    config::Config full;
    full.commands.allowed_gids = std::vector<std::uint32_t>{100};
    nlohmann::json doc = config_to_json(full);
    constexpr std::size_t kRecord = 10;
    for (std::size_t off = 1; off + kRecord <= size; off += kRecord) apply_edit(doc, data + off);
    edited = doc.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    data = reinterpret_cast<const std::uint8_t*>(edited.data());
    size = edited.size();
  }
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const Outcome first = parse(text, kOrigin);

  if (first.config) {
    // Written back out, the accepted config reads back as itself.
    const std::string dumped = first.config->dump();
    const Outcome again = parse(dumped, kOrigin);
    FUZZ_CHECK(again.config.has_value(), "the dump of an accepted config is rejected: " +
                                             (again.problems.empty() ? std::string() : again.problems.front()) + "\n" +
                                             dumped);
    FUZZ_CHECK(*again.config == *first.config,
               "round trip changed the config:\n" + dumped + "\n" + again.config->dump());
  }

  static InputFile file;
  const std::string& path = file.write(text);
  try {
    const config::Config c = config::load_config(path);
    FUZZ_CHECK(first.config && config_to_json(c) == *first.config, "load_config accepted what parse_config did not");
    FUZZ_CHECK(c.origin_dir == "/proc/self/fd", "origin_dir = " + c.origin_dir.string());
  } catch (const config::ConfigError& e) {
    FUZZ_CHECK(!first.config, "load_config rejected what parse_config accepted: " + std::string(e.what()));
    // The same problems, with the path as the origin.
    const Outcome via_path = parse(text, path);
    FUZZ_CHECK(e.problems() == via_path.problems, "load_config's problems differ from parse_config's");
  }
  return 0;
}

}  // namespace tank::fuzz
