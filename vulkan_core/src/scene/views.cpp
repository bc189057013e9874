#include "scene/views.h"

#include <cmath>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <vector>

#include "common/error.h"

namespace wbvh {
namespace {

using Json = nlohmann::json;

struct Reader {
  std::string file;
  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw Error(file + ": " + field + ": " + problem);
  }

  const Json& member(const Json& object, const std::string& where, const char* key) const {
    const auto it = object.find(key);
    if (it == object.end()) fail(where + "." + key, "missing");
    return *it;
  }

  float number(const Json& value, const std::string& field) const {
    if (!value.is_number()) fail(field, "expected a number, got " + value.dump());
    const double d = value.get<double>();
    if (!std::isfinite(static_cast<float>(d))) fail(field, "not a finite single-precision number");
    return static_cast<float>(d);
  }

  std::array<float, 3> vec3(const Json& value, const std::string& field) const {
    if (!value.is_array() || value.size() != 3) fail(field, "expected an array of 3 numbers, got " + value.dump());
    return {number(value[0], field + "[0]"), number(value[1], field + "[1]"), number(value[2], field + "[2]")};
  }
};

double length(const std::array<double, 3>& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

}  // namespace

std::vector<View> load_views(const std::filesystem::path& path) {
  const Reader r{path.string()};
  // A directory opens as a stream and fails only on reading, deep in the parser.
  std::error_code status_error;
  const auto status = std::filesystem::status(path, status_error);
  if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
    throw Error(r.file + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(r.file + ": cannot open the views file");
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (!in.good() && !in.eof()) throw Error(r.file + ": cannot read the views file");

  // nlohmann::json keeps the last of duplicate keys silently; a views file
  // with one is ambiguous, so the keys seen in each open object are tracked.
  std::vector<std::set<std::string>> open_objects;
  const auto refuse_duplicate_keys = [&](int, Json::parse_event_t event, Json& parsed) {
    if (event == Json::parse_event_t::object_start) open_objects.emplace_back();
    if (event == Json::parse_event_t::object_end) open_objects.pop_back();
    if (event == Json::parse_event_t::key && !open_objects.back().insert(parsed.get<std::string>()).second)
      r.fail("\"" + parsed.get<std::string>() + "\"", "duplicate key (an object may name each key once)");
    return true;
  };
  Json doc;
  try {
    doc = Json::parse(text, refuse_duplicate_keys);
  } catch (const Json::exception& e) {  // parse_error, and out_of_range for a number beyond double
    throw Error(r.file + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object()) r.fail("(top level)", "expected an object with a \"views\" array");
  for (const auto& [key, value] : doc.items())
    if (key != "views") r.fail(key, "unknown field (only \"views\" is allowed)");
  const Json& list = r.member(doc, "(top level)", "views");
  if (!list.is_array() || list.empty()) r.fail("views", "expected a non-empty array");

  static const std::set<std::string> kFields{"name", "position", "look_at", "up", "fov_y_deg"};
  std::vector<View> views;
  std::set<std::string> names;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string where = "views[" + std::to_string(i) + "]";
    const Json& v = list[i];
    if (!v.is_object()) r.fail(where, "expected an object");
    for (const auto& [key, value] : v.items())
      if (!kFields.contains(key)) r.fail(where + "." + key, "unknown field");
    View view;
    const Json& name = r.member(v, where, "name");
    if (!name.is_string()) r.fail(where + ".name", "expected a string");
    view.name = name.get<std::string>();
    if (view.name.empty() || view.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                         "0123456789_-") != std::string::npos)
      r.fail(where + ".name", "\"" + view.name + "\" must be non-empty and use only A-Z a-z 0-9 _ -");
    if (!names.insert(view.name).second) r.fail(where + ".name", "\"" + view.name + "\" is used twice");
    view.position = r.vec3(r.member(v, where, "position"), where + ".position");
    view.look_at = r.vec3(r.member(v, where, "look_at"), where + ".look_at");
    view.up = r.vec3(r.member(v, where, "up"), where + ".up");
    view.fov_y_deg = r.number(r.member(v, where, "fov_y_deg"), where + ".fov_y_deg");
    if (!(view.fov_y_deg > 0.0f && view.fov_y_deg < 180.0f)) r.fail(where + ".fov_y_deg", "must be in (0, 180)");

    std::array<double, 3> forward, up{view.up[0], view.up[1], view.up[2]};
    for (int k = 0; k < 3; ++k) forward[k] = double(view.look_at[k]) - view.position[k];
    if (length(forward) == 0.0) r.fail(where + ".look_at", "equals the position");
    if (length(up) == 0.0) r.fail(where + ".up", "is the zero vector");
    const std::array<double, 3> side{forward[1] * up[2] - forward[2] * up[1], forward[2] * up[0] - forward[0] * up[2],
                                     forward[0] * up[1] - forward[1] * up[0]};
    if (length(side) <= 1e-6 * length(forward) * length(up))
      r.fail(where + ".up", "is parallel to the viewing direction");
    views.push_back(view);
  }
  return views;
}

void write_views(const std::filesystem::path& path, const std::vector<View>& views) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const View& v : views)
    list.push_back({{"name", v.name}, {"position", v.position}, {"look_at", v.look_at}, {"up", v.up},
                    {"fov_y_deg", v.fov_y_deg}});
  std::ofstream out(path);
  out << nlohmann::ordered_json{{"views", list}}.dump(2) << "\n";
  if (!out) throw Error(path.string() + ": cannot write the views file");
}

}  // namespace wbvh
