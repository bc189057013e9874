#include "cli/parameter_options.h"

#include <algorithm>
#include <optional>

#include "common/error.h"

namespace wbvh::cli {
namespace {

// The help text with what is allowed, and the value's kind for --help.
std::string help_of(const Parameter& p) {
  return p.type == ParameterType::kChoice ? p.help + " [" + choices_text(p) + "]" : p.help;
}
const char* type_name(const Parameter& p) {
  switch (p.type) {
    case ParameterType::kInteger:
      return "UINT";
    case ParameterType::kReal:
      return "REAL";
    case ParameterType::kExtent:
      return "WxH";
    default:
      return "TEXT";
  }
}

}  // namespace

ParameterOptions::ParameterOptions(CLI::App& app, const std::string& command, const RunParameters& defaults)
    : defaults_(defaults) {
  for (const Parameter& p : parameter_table()) {
    if (std::find(p.commands.begin(), p.commands.end(), command) == p.commands.end()) continue;
    Entry& entry = entries_.emplace_back(Entry{&p, command == "verify" && p.verify_axis, {}});
    const ParameterValue current = p.get(defaults);
    if (p.type == ParameterType::kFlag) {
      entry.flag = current.get<bool>();
      app.add_flag(p.flag, entry.flag, help_of(p));
    } else if (entry.axis) {
      // By default verify checks every value a choice can take.
      if (p.type == ParameterType::kChoice)
        for (const ParameterValue& c : p.choices) entry.texts.push_back(parameter_text(p, c));
      else
        entry.texts.push_back(parameter_text(p, current));
      app.add_option(p.flag, entry.texts, help_of(p) + " (a comma-separated list: verify each)")
          ->delimiter(',')
          ->type_name(type_name(p))
          ->capture_default_str();
    } else {
      entry.texts.push_back(parameter_text(p, current));
      app.add_option(p.flag, entry.texts.front(), help_of(p))->type_name(type_name(p))->capture_default_str();
    }
  }
}

std::vector<RunParameters> ParameterOptions::variants() const {
  std::vector<RunParameters> result{defaults_};
  for (const Entry& e : entries_) {
    std::vector<RunParameters> next;
    for (const RunParameters& partial : result) {
      if (e.parameter->type == ParameterType::kFlag) {
        RunParameters v = partial;
        e.parameter->put(v, e.flag);
        next.push_back(v);
        continue;
      }
      for (const std::string& text : e.texts) {
        RunParameters v = partial;
        e.parameter->put(v, parse_parameter(*e.parameter, text));
        next.push_back(v);
      }
    }
    result = std::move(next);
  }
  // Verify's axes may combine values that exclude each other (the CWBVH is
  // 8-wide only): such combinations are left out, unless nothing else is left.
  std::vector<RunParameters> valid;
  std::optional<Error> first_error;
  for (const RunParameters& v : result) {
    try {
      check_parameters(v);
      valid.push_back(v);
    } catch (const Error& e) {
      if (!first_error) first_error = e;
    }
  }
  if (valid.empty()) throw *first_error;
  return valid;
}

RunParameters ParameterOptions::values() const {
  const std::vector<RunParameters> all = variants();
  return all.front();  // without axes there is exactly one
}

std::vector<const Parameter*> ParameterOptions::axes() const {
  std::vector<const Parameter*> result;
  for (const Entry& e : entries_)
    if (e.axis) result.push_back(e.parameter);
  return result;
}

}  // namespace wbvh::cli
