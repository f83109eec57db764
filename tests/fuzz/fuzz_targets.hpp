// The fuzz targets' entry functions. Each takes one input as libFuzzer hands
// it, runs it through the real code and checks that code's invariants; a
// broken invariant aborts with a message (libFuzzer keeps the input as a
// crash). The same functions run in the normal suite, over every file of
// tests/fuzz/corpus/<target>/ and tests/fuzz/regressions/<target>/
// (fuzz_corpus_test.cpp); the fuzzer executables add only libFuzzer's main.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace tank::fuzz {

// A config document (parse_config, load_config).
int config_one_input(const std::uint8_t* data, std::size_t size);
// A scenario document over config/tankd.json (parse_run), the same bytes as
// an experiment (parse_experiment) and as one fault object (parse_fault).
int scenario_one_input(const std::uint8_t* data, std::size_t size);
// A byte stream sent to the command socket in reads of fuzzer-chosen sizes
// (CommandStream + handle_command).
int command_one_input(const std::uint8_t* data, std::size_t size);
// A sequence of kernel CAN frames and clock steps through the E2E receivers.
int can_one_input(const std::uint8_t* data, std::size_t size);

// Names the input being run (a corpus file) in invariant_failed's message.
void set_current_input(std::string name);

// Prints the broken invariant and aborts.
[[noreturn]] void invariant_failed(const char* condition, const char* file, int line, const std::string& detail);

}  // namespace tank::fuzz

// `detail` is evaluated only when `condition` is false.
#define FUZZ_CHECK(condition, detail)                                                           \
  do {                                                                                          \
    if (!(condition)) ::tank::fuzz::invariant_failed(#condition, __FILE__, __LINE__, (detail)); \
  } while (0)
