#include "tank/cli/generated_files.hpp"

#include <fstream>
#include <map>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace tank::cli {

std::optional<std::string> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string first_difference(const std::string& want, const std::string& have) {
  std::istringstream a(want);
  std::istringstream b(have);
  std::string la;
  std::string lb;
  for (int n = 1;; ++n) {
    const bool ga = static_cast<bool>(std::getline(a, la));
    const bool gb = static_cast<bool>(std::getline(b, lb));
    if (!ga && !gb) return "";
    if (!ga || !gb || la != lb) {
      return "line " + std::to_string(n) + ": generated \"" + (ga ? la : "<end>") + "\", committed \"" +
             (gb ? lb : "<end>") + "\"";
    }
  }
}

std::string rewrite_generated_blocks(const std::string& doc, const std::map<std::string, std::string>& blocks,
                                     const std::string& name_for_errors) {
  std::map<std::string, int> seen;
  std::istringstream in(doc);
  std::string out;
  std::string line;
  int line_no = 0;
  constexpr std::string_view kBegin = "<!-- BEGIN GENERATED ";
  constexpr std::string_view kEnd = "<!-- END GENERATED ";
  const auto fail = [&](const std::string& what) {
    throw std::runtime_error(name_for_errors + ":" + std::to_string(line_no) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++line_no;
    out += line + "\n";
    if (!line.starts_with(kBegin)) {
      if (line.starts_with(kEnd)) fail("END without BEGIN: " + line);
      continue;
    }
    const std::string name = line.substr(kBegin.size(), line.rfind(" -->") - kBegin.size());
    const auto it = blocks.find(name);
    if (it == blocks.end() || line != std::string(kBegin) + name + " -->") fail("unknown generated block: " + line);
    ++seen[name];
    out += it->second;
    const std::string end = std::string(kEnd) + name + " -->";
    bool closed = false;
    while (std::getline(in, line)) {
      ++line_no;
      if (line == end) {
        out += line + "\n";
        closed = true;
        break;
      }
      if (line.starts_with(kBegin) || line.starts_with(kEnd)) fail("expected " + end + ", got " + line);
    }
    if (!closed) fail("block " + name + " has no " + end);
  }
  std::string missing;
  for (const auto& [name, text] : blocks) {
    if (seen[name] == 0) missing += (missing.empty() ? "" : ", ") + name;
    if (seen[name] > 1) throw std::runtime_error(name_for_errors + ": block " + name + " appears more than once");
  }
  if (!missing.empty()) throw std::runtime_error(name_for_errors + ": missing generated blocks: " + missing);
  return out;
}

void write_generated(std::string_view tool, const std::string& dir, const GeneratedFiles& files) {
  for (const auto& [path, text] : files) {
    const std::string full = dir + "/" + path;
    if (read_file(full) == text) continue;
    std::ofstream out(full, std::ios::binary);
    out << text;
    if (!out.flush()) throw std::runtime_error(full + ": cannot write");
    std::cout << tool << ": wrote " << full << "\n";
  }
}

int check_generated(std::string_view tool, const std::string& dir, const GeneratedFiles& files,
                    std::string_view source, std::string_view hint) {
  int rc = 0;
  for (const auto& [path, text] : files) {
    const auto have = read_file(dir + "/" + path);
    if (have == text) {
      std::cout << tool << ": " << path << " is up to date\n";
      continue;
    }
    std::cerr << tool << ": " << path << " differs from what " << source << " gives ("
              << (have ? first_difference(text, *have) : std::string("the file is missing")) << ")\n";
    rc = 1;
  }
  if (rc != 0) std::cerr << tool << ": " << source << " is the source; regenerate with: " << hint << "\n";
  return rc;
}

}  // namespace tank::cli
