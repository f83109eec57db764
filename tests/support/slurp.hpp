// A file's whole content as bytes ("" when it cannot be read): what the
// tests compare written files by.
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace tank::test {

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace tank::test
