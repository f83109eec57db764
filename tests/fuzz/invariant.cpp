#include <cstdio>
#include <cstdlib>
#include <utility>

#include "fuzz_targets.hpp"

namespace tank::fuzz {

namespace {
std::string& current_input() {
  static std::string name;
  return name;
}
}  // namespace

void set_current_input(std::string name) { current_input() = std::move(name); }

void invariant_failed(const char* condition, const char* file, int line, const std::string& detail) {
  std::fprintf(stderr, "%s:%d: invariant broken: %s\n  %s\n", file, line, condition, detail.c_str());
  if (!current_input().empty()) std::fprintf(stderr, "  input: %s\n", current_input().c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace tank::fuzz
