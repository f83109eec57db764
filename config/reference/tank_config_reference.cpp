// tank-config-reference: the configuration reference, generated from the key
// and fault tables (config/src/keys.cpp, config_rules.cpp, scenario_keys.cpp,
// fault_table.cpp), so that the docs, the man page and the editors' schema
// cannot drift from the reader.
//
//   --doc FILE      FILE (docs/configuration.md) with its generated blocks
//                   (<!-- BEGIN GENERATED name --> ... <!-- END GENERATED name -->)
//                   rewritten, on stdout; the prose around them is kept
//   --man           man/tankd.json.5 (mdoc) on stdout
//   --schema        config/tankd.schema.json (JSON Schema 2020-12) on stdout
//   --scenario-schema  config/scenario.schema.json on stdout
//   --experiment-schema  config/experiment.schema.json on stdout
//   --write DIR     rewrites these five files under the source tree DIR
//   --check DIR     exit 1, naming each file and how to regenerate it, when a
//                   committed file differs from what the tables give
//   --validate F..  parses each F as tankd.json: "F: valid" or its problems
//                   (exit 78), for the tests that compare schema and reader
//   --validate-scenario F..  the same for scenario files
//   --validate-experiment F..  the same for experiment files (any scenario
//                   file is one too)
//
// Not installed: a build and test tool.
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "tank/cli/generated_files.hpp"

#include "reference.hpp"
#include "tank/config/config.hpp"
#include "tank/config/json_reader.hpp"

using tank::config::reference::example_experiment_problems;
using tank::config::reference::example_problems;
using tank::config::reference::experiment_schema;
using tank::config::reference::GenerateError;
using tank::config::reference::kExampleConfig;
using tank::config::reference::man_page;
using tank::config::reference::rewrite_doc;
using tank::config::reference::scenario_schema;
using tank::config::reference::schema;

namespace {

using tank::cli::read_file;

namespace cfg = tank::config;

constexpr const char* kDocPath = "docs/configuration.md";
constexpr const char* kManPath = "man/tankd.json.5";
constexpr const char* kSchemaPath = "config/tankd.schema.json";
constexpr const char* kScenarioSchemaPath = "config/scenario.schema.json";
constexpr const char* kExperimentSchemaPath = "config/experiment.schema.json";
constexpr int kExitConfig = 78;

void check_examples() {
  (void)cfg::parse_config(kExampleConfig, "the man page's example");  // throws when it went stale
  if (example_problems().size() != 3) throw GenerateError("the example problems changed in number");
  if (example_experiment_problems().size() != 4) {
    throw GenerateError("the example experiment problems changed in number");
  }
}

// path relative to the source tree -> its generated text.
std::vector<std::pair<std::string, std::string>> generated(const std::string& dir) {
  const std::string doc_path = dir + "/" + kDocPath;
  const auto doc = read_file(doc_path);
  if (!doc) throw GenerateError(doc_path + ": cannot read (the prose around the generated blocks lives there)");
  return {{kDocPath, rewrite_doc(*doc, doc_path)},
          {kManPath, man_page()},
          {kSchemaPath, schema()},
          {kScenarioSchemaPath, scenario_schema()},
          {kExperimentSchemaPath, experiment_schema()}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "tank-config-reference: docs/configuration.md's tables, tankd.json(5) and tankd.schema.json from the "
      "config key and fault tables"};
  std::string doc;
  bool man = false;
  bool want_schema = false;
  bool want_scenario_schema = false;
  bool want_experiment_schema = false;
  std::vector<std::string> validate_scenario;
  std::vector<std::string> validate_experiment;
  std::string write_dir;
  std::string check_dir;
  std::vector<std::string> validate;
  std::string hint = "cmake --build BUILD --target config-reference";
  auto* modes = app.add_option_group("mode")->require_option(1);
  modes->add_option("--doc", doc, "print FILE with its generated blocks rewritten");
  modes->add_flag("--man", man, "print man/tankd.json.5");
  modes->add_flag("--schema", want_schema, "print config/tankd.schema.json");
  modes->add_option("--write", write_dir, "rewrite the generated files under the source tree DIR");
  modes->add_option("--check", check_dir, "fail when a file under DIR differs from the generated one");
  modes->add_flag("--scenario-schema", want_scenario_schema, "print config/scenario.schema.json");
  modes->add_flag("--experiment-schema", want_experiment_schema, "print config/experiment.schema.json");
  modes->add_option("--validate", validate, "parse each FILE as tankd.json and report");
  modes->add_option("--validate-scenario", validate_scenario,
                    "parse each FILE as a scenario (over an empty config) and report");
  modes->add_option("--validate-experiment", validate_experiment,
                    "parse each FILE as an experiment (over an empty config) and report");
  app.add_option("--regenerate-hint", hint, "the command --check names to regenerate");
  CLI11_PARSE(app, argc, argv);

  try {
    check_examples();
    if (!validate.empty()) {
      int rc = 0;
      for (const auto& f : validate) {
        try {
          (void)cfg::load_config(f);
          std::cout << f << ": valid\n";
        } catch (const cfg::ConfigError& e) {
          for (const auto& p : e.problems()) std::cout << f << ": " << p << "\n";
          rc = kExitConfig;
        }
      }
      return rc;
    }
    if (!validate_scenario.empty() || !validate_experiment.empty()) {
      const bool experiment = !validate_experiment.empty();
      int rc = 0;
      for (const auto& f : experiment ? validate_experiment : validate_scenario) {
        try {
          if (experiment) {
            (void)cfg::parse_experiment("{}", "config", cfg::read_text_file(f), f);
          } else {
            (void)cfg::parse_run("{}", "config", cfg::read_text_file(f), f);
          }
          std::cout << f << ": valid\n";
        } catch (const cfg::ConfigError& e) {
          for (const auto& p : e.problems()) std::cout << f << ": " << p << "\n";
          rc = kExitConfig;
        }
      }
      return rc;
    }
    if (want_scenario_schema) {
      std::cout << scenario_schema();
      return 0;
    }
    if (want_experiment_schema) {
      std::cout << experiment_schema();
      return 0;
    }
    if (!doc.empty()) {
      const auto text = read_file(doc);
      if (!text) throw GenerateError(doc + ": cannot read");
      std::cout << rewrite_doc(*text, doc);
      return 0;
    }
    if (man) {
      std::cout << man_page();
      return 0;
    }
    if (want_schema) {
      std::cout << schema();
      return 0;
    }
    if (!write_dir.empty()) {
      tank::cli::write_generated("tank-config-reference", write_dir, generated(write_dir));
      return 0;
    }
    return tank::cli::check_generated("tank-config-reference", check_dir, generated(check_dir),
                                      "the tables (config/src/keys.cpp, config_rules.cpp, scenario_keys.cpp, "
                                      "fault_table.cpp)",
                                      hint);
  } catch (const GenerateError& e) {
    std::cerr << "tank-config-reference: " << e.what() << "\n";
    return 1;
  } catch (const cfg::ConfigError& e) {
    std::cerr << "tank-config-reference: " << e.what() << "\n";
    return 1;
  } catch (const std::runtime_error& e) {  // what tank::cli's file helpers throw
    std::cerr << "tank-config-reference: " << e.what() << "\n";
    return 1;
  }
}
