#pragma once
// The parameter table's flags on a subcommand (params/parameters.h): every
// parameter the command takes, with its help and default. `wbvh verify`
// takes a list for each verify axis and checks every combination.
#include <CLI/CLI.hpp>
#include <deque>
#include <string>
#include <vector>

#include "params/parameters.h"

namespace wbvh::cli {

class ParameterOptions {
 public:
  // `defaults` are the command's own starting values (verify renders
  // smaller images than run); the flags' help shows them.
  ParameterOptions(CLI::App& app, const std::string& command, const RunParameters& defaults);

  // After parsing: the defaults with every flag applied, checked.
  RunParameters values() const;
  // Every combination of the verify axes' values, in table order (the
  // first axis varies slowest), each checked.
  std::vector<RunParameters> variants() const;
  // The verify axes, for naming a variant.
  std::vector<const Parameter*> axes() const;

 private:
  struct Entry {
    const Parameter* parameter;
    bool axis;                       // takes a comma-separated list
    std::vector<std::string> texts;  // the flag's value(s)
    bool flag = false;               // ParameterType::kFlag
  };
  RunParameters defaults_;
  std::deque<Entry> entries_;  // CLI11 keeps references into them
};

}  // namespace wbvh::cli
