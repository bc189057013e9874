// `wbvh scene`: load a scene and report what the core sees (triangle count,
// degenerate triangles, bounds, content hash, load time).
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "cli/json_blocks.h"
#include "common/json_output.h"
#include "scene/ply.h"

namespace wbvh::cli {
namespace {

CommandAction setup_scene(CLI::App& sub, GlobalOptions& global) {
  auto scene_path = std::make_shared<std::string>();
  sub.add_option("--scene", *scene_path, "Binary little-endian PLY triangle mesh")->required();
  return [scene_path, &global] {
    const auto start = std::chrono::steady_clock::now();
    const Mesh mesh = load_ply(*scene_path);
    const double load_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

    if (global.json) {
      nlohmann::ordered_json scene = scene_json(mesh);
      scene["load_ms"] = load_ms;
      emit_json({{"scene", scene}});
      return 0;
    }
    const gpu::Aabb& b = mesh.bounds;
    std::printf("scene      %s\n", mesh.path.c_str());
    std::printf("sha256     %s\n", mesh.sha256.c_str());
    std::printf("triangles  %zu (%zu degenerate)\n", mesh.triangles.size(), mesh.degenerate);
    std::printf("bounds     [%g, %g, %g] .. [%g, %g, %g]\n", b.min_x, b.min_y, b.min_z, b.max_x, b.max_y,
                b.max_z);
    std::printf("load       %.1f ms\n", load_ms);
    return 0;
  };
}

}  // namespace

WBVH_COMMAND("scene", "Load a scene and print its triangle count, bounds and hash", setup_scene);

}  // namespace wbvh::cli
