// `wbvh info`: every Vulkan device present and what it can do.
#include <cstdio>

#include "cli/command.h"
#include "common/error.h"
#include "common/json_output.h"
#include "device/context.h"
#include "device/info.h"

namespace wbvh::cli {
namespace {

void print_text(const nlohmann::ordered_json& d, bool is_default) {
  auto yes = [](bool b) { return b ? "yes" : "no"; };
  std::printf("[%u] %s%s\n", d["index"].get<unsigned>(), d["name"].get<std::string>().c_str(),
              is_default ? "  (default)" : "");
  std::printf("    vendor %s (0x%04x), type %s, Vulkan %s\n", d["vendor"].get<std::string>().c_str(),
              d["vendor_id"].get<unsigned>(), d["type"].get<std::string>().c_str(),
              d["api_version"].get<std::string>().c_str());
  std::printf("    uuid %s, driver uuid %s, pci %s\n", d["uuid"].get<std::string>().c_str(),
              d["driver_uuid"].get<std::string>().c_str(),
              d["pci_bus"].is_null() ? "unknown (no VK_EXT_pci_bus_info)" : d["pci_bus"].get<std::string>().c_str());
  std::printf("    driver %s: %s\n", d["driver"].get<std::string>().c_str(),
              d["driver_info"].get<std::string>().c_str());
  const auto& sc = d["subgroup_size_control"];
  std::printf("    subgroup size %u (size control %s, %u..%u)\n", d["subgroup_size"].get<unsigned>(),
              yes(sc["supported"]), sc["min"].get<unsigned>(), sc["max"].get<unsigned>());
  std::printf("    timestamps %.3f ns/tick, %u valid bits\n", d["timestamp_period_ns"].get<double>(),
              d["timestamp_valid_bits"].get<unsigned>());
  std::printf("    shader clock %s (subgroup %s, device %s)\n", yes(d["shader_clock"]["supported"]),
              yes(d["shader_clock"]["subgroup"]), yes(d["shader_clock"]["device"]));
  std::printf("    pipeline executable properties %s, ray query %s\n",
              yes(d["pipeline_executable_properties"]), yes(d["ray_query"]));
  const auto& wg = d["max_workgroup_size"];
  std::printf("    max workgroup %ux%ux%u, %u invocations, %u bytes shared\n", wg[0].get<unsigned>(),
              wg[1].get<unsigned>(), wg[2].get<unsigned>(), d["max_workgroup_invocations"].get<unsigned>(),
              d["max_shared_memory_bytes"].get<unsigned>());
  for (const auto& h : d["memory_heaps"])
    std::printf("    heap %.1f GiB%s\n", h["size_bytes"].get<double>() / (1 << 30),
                h["device_local"].get<bool>() ? " device-local" : "");
}

CommandAction setup(CLI::App&, GlobalOptions& global) {
  return [&global] {
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkInstance instance = create_instance(false, &messenger);
    const auto devices = enumerate_devices(instance);
    // Where the selection (--device, --device-type or their variables) matches nothing, the
    // listing is printed all the same (selected_device null, selection_error saying why),
    // and the exit code is an error's, as every other command's would be.
    nlohmann::ordered_json chosen = nullptr;
    std::string selection_error;
    try {
      chosen = select_device(devices, global.device, global.device_type);
    } catch (const Error& e) {
      selection_error = e.what();
    }
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (std::uint32_t i = 0; i < devices.size(); ++i) list.push_back(describe_device(devices[i], i));
    vkDestroyInstance(instance, nullptr);
    if (global.json) {
      nlohmann::ordered_json document{{"selected_device", chosen}, {"devices", list}};
      if (!selection_error.empty()) document["selection_error"] = selection_error;
      emit_json(document);
    } else {
      for (const auto& d : list) print_text(d, d["index"] == chosen);
    }
    if (selection_error.empty()) return 0;
    std::fprintf(stderr, "wbvh: error: %s\n", selection_error.c_str());
    return static_cast<int>(ExitCode::kError);
  };
}

}  // namespace
WBVH_COMMAND("info", "List Vulkan devices and their capabilities", setup);
}  // namespace wbvh::cli
