#include "params/variants.h"

#include <cctype>

#include "common/error.h"

namespace wbvh {

// params/variants.json as CMake embedded it (variants_declaration.cpp).
extern const char kVariantsDeclaration[];

namespace {

std::vector<Variant> parse() {
  const nlohmann::json doc = nlohmann::json::parse(kVariantsDeclaration);
  std::vector<Variant> result;
  for (const nlohmann::json& v : doc.at("variants")) {
    Variant& variant = result.emplace_back();
    variant.name = v.at("name").get<std::string>();
    variant.parameter = v.at("parameter").get<std::string>();
    variant.help = v.at("help").get<std::string>();
    if (!v.at("kernel").is_null()) variant.kernel = v.at("kernel").get<std::string>();
    if (variant.kernel && variant.kernel->find("{stage}") == std::string::npos)
      throw Error("internal: params/variants.json: " + variant.name + "'s kernel pattern lacks {stage}");
    variant.kernels = v.at("kernels").get<std::map<std::string, std::string>>();
    variant.scheduler = v.at("scheduler").get<bool>();
    if (v.contains("traced_by")) variant.traced_by = v.at("traced_by").get<std::string>();
    for (const auto& [parameter, rule] : v.at("requires").items())
      variant.required[parameter] = {rule.at("values").get<std::vector<nlohmann::json>>(),
                                     rule.at("why").get<std::string>()};
    if (!v.at("encoder").is_null()) variant.encoder = v.at("encoder").get<std::string>();
    if (const nlohmann::json& s = v.at("stack"); !s.is_null())
      variant.stack = VariantStack{s.at("entry_bytes").get<std::map<std::string, std::uint32_t>>(),
                                   s.at("default_entries").get<std::map<std::string, std::uint32_t>>(),
                                   s.at("memory").get<std::string>()};
  }
  return result;
}

std::string display_name(const std::string& language) { return language == "glsl" ? "GLSL" : "Slang"; }

}  // namespace

std::string Variant::kernel_name(const std::string& language, const std::string& stage, bool clock) const {
  if (!kernel || !kernels.contains(language))
    throw Error("--" + parameter + " " + name + " with --language " + language + ": the " + name + " kernels are " +
                    languages_text() + " only",
                ExitCode::kUnsupported);
  std::string pattern = *kernel;
  pattern.replace(pattern.find("{stage}"), 7, stage);
  return std::string(language == "glsl" ? "trace/" : "trace/" + language + "/") + pattern + (clock ? "_clock" : "");
}

std::string Variant::languages_text() const {
  std::string text;
  for (const auto& [language, file] : kernels) text += (text.empty() ? "" : " and ") + display_name(language);
  return text.empty() ? "host" : text;
}

const std::vector<Variant>& variants() {
  static const std::vector<Variant> all = parse();
  return all;
}

const Variant& find_variant(std::string_view parameter, std::string_view name) {
  for (const Variant& v : variants())
    if (v.parameter == parameter && v.name == name) return v;
  throw Error("unknown " + std::string(parameter) + " " + std::string(name));
}

std::vector<nlohmann::json> variant_names(std::string_view parameter) {
  std::vector<nlohmann::json> names;
  for (const Variant& v : variants())
    if (v.parameter == parameter) names.emplace_back(v.name);
  return names;
}

nlohmann::ordered_json variants_json() {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const Variant& v : variants()) {
    nlohmann::ordered_json required = nlohmann::ordered_json::object();
    for (const auto& [parameter, rule] : v.required) required[parameter] = {{"values", rule.values}, {"why", rule.why}};
    nlohmann::ordered_json languages = nlohmann::ordered_json::array();
    for (const auto& [language, file] : v.kernels) languages.push_back(language);
    nlohmann::ordered_json stack;
    if (v.stack)
      stack = {{"entry_bytes", v.stack->entry_bytes},
               {"default_entries", v.stack->default_entries},
               {"memory", v.stack->memory}};
    list.push_back({{"name", v.name},
                    {"parameter", v.parameter},
                    {"help", v.help},
                    {"languages", languages},
                    {"kernels", v.kernels},
                    {"traced_by", v.traced_by ? nlohmann::ordered_json(*v.traced_by) : nlohmann::ordered_json()},
                    {"requires", required},
                    {"encoder", v.encoder ? nlohmann::ordered_json(*v.encoder) : nlohmann::ordered_json()},
                    {"stack", stack}});
  }
  return list;
}

}  // namespace wbvh
