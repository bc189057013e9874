#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "common/error.h"

namespace wbvh {

// An enumeration's names, declared once beside it: to_string, the
// *_from_string parsers and the parameter table's choices all read them.
template <typename E>
struct EnumName {
  E value;
  const char* name;
};
template <typename E, std::size_t N>
std::vector<std::string> enum_names(const EnumName<E> (&names)[N]) {
  std::vector<std::string> result;
  for (const EnumName<E>& n : names) result.emplace_back(n.name);
  return result;
}
template <typename E, std::size_t N>
std::string enum_name(const EnumName<E> (&names)[N], E value) {
  for (const EnumName<E>& n : names)
    if (n.value == value) return n.name;
  return "";
}
// Throws wbvh::Error ("unknown WHAT NAME") for a name not in `names`.
template <typename E, std::size_t N>
E enum_value(const EnumName<E> (&names)[N], const std::string& name, const char* what) {
  for (const EnumName<E>& n : names)
    if (name == n.name) return n.value;
  throw Error(std::string("unknown ") + what + " " + name);
}

}  // namespace wbvh
