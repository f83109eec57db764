// The generators' convention for the files they write into the source tree
// (tank-config-reference, tank-telemetry-reference, tank-names): --write
// rewrites what differs, --check names each stale file and the first line
// where it differs, so that a committed copy cannot drift from its table.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tank::cli {

// Path below the source tree -> the text the tables give for it.
using GeneratedFiles = std::vector<std::pair<std::string, std::string>>;

// The whole file, or nullopt when it cannot be read.
std::optional<std::string> read_file(const std::string& path);

// The first line where two texts differ ("line N: generated "...", committed
// "..."), empty when they are equal.
std::string first_difference(const std::string& want, const std::string& have);

// `doc` with the content of every generated block replaced by its text in
// `blocks`: a block is the lines between "<!-- BEGIN GENERATED name -->" and
// "<!-- END GENERATED name -->", and the prose around the blocks is kept.
// Throws std::runtime_error naming `name_for_errors` and the line for an
// unknown, unclosed, nested, missing or repeated block.
std::string rewrite_generated_blocks(const std::string& doc, const std::map<std::string, std::string>& blocks,
                                     const std::string& name_for_errors);

// Rewrites each file under `dir` whose text differs, saying "TOOL: wrote
// PATH" on stdout; throws std::runtime_error naming a file it cannot write.
void write_generated(std::string_view tool, const std::string& dir, const GeneratedFiles& files);

// Compares each file under `dir`: "TOOL: PATH is up to date" on stdout, or
// on stderr "TOOL: PATH differs from what SOURCE gives (first difference)";
// when any differs, then "TOOL: SOURCE is the source; regenerate with: HINT".
// Returns 0 when all are up to date, else 1 (the exit status).
int check_generated(std::string_view tool, const std::string& dir, const GeneratedFiles& files,
                    std::string_view source, std::string_view hint);

}  // namespace tank::cli
