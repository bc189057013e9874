// libFuzzer target: load_views on arbitrary bytes either returns views that
// hold what the views reader promises or throws wbvh::Error; anything else
// (a crash, a sanitizer report, another exception) is a finding.
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "common/error.h"
#include "in_memory_file.h"
#include "scene/views.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const InMemoryFile file;
  try {
    const auto views = wbvh::load_views(file.write(data, size));
    if (views.empty()) std::abort();
    for (const auto& v : views)
      if (v.name.empty() || !(v.fov_y_deg > 0 && v.fov_y_deg < 180)) std::abort();
  } catch (const wbvh::Error&) {
  }
  return 0;
}
