// Build-time Slang -> SPIR-V compiler for the embedded shader table.
//
// The slangpy wheel ships the Slang compiler library (libslang-compiler.so)
// and slang.h but no slangc executable, so this tool drives the library
// through its C++ API (createGlobalSession, createSession with one SPIR-V
// target, loadModule, findEntryPointByName, link, getEntryPointCode) and
// writes the code the way `glslangValidator --vn NAME` does: a C header with
// `const uint32_t NAME[] = {...};`, so vulkan_core/CMakeLists.txt embeds it
// like any GLSL shader.
//
//   slang_compile [-I DIR]... [-D NAME[=VALUE]]... [--entry NAME]
//                 [--profile spirv_1_5] [--fp-mode default|fast|precise]
//                 --vn VAR -o OUT.h [--depfile OUT.d] [--spv OUT.spv]
//                 SOURCE.slang
//
// The depfile (Makefile syntax, as CMake's DEPFILE wants) lists the source,
// every #include'd file and every imported module, so editing any of them
// recompiles the shader. The SPIR-V goes through a small post-pass
// (spirv_post_pass.h; --keep-local-size-id / --keep-source-language skip its
// two rewrites, for diagnosis only).
#include <slang.h>

#include "spirv_post_pass.h"

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

// Minimal owning pointer for Slang's COM-style objects (the wheel does not
// ship slang-com-ptr.h).
template <class T>
class Ref {
 public:
  Ref() = default;
  ~Ref() { reset(); }
  Ref(const Ref&) = delete;
  Ref& operator=(const Ref&) = delete;
  T** put() {
    reset();
    return &p_;
  }
  T* get() const { return p_; }
  T* operator->() const { return p_; }
  explicit operator bool() const { return p_ != nullptr; }
  void reset() {
    if (p_) p_->release();
    p_ = nullptr;
  }

 private:
  T* p_ = nullptr;
};

struct Options {
  std::vector<std::string> includes;
  std::vector<std::pair<std::string, std::string>> defines;
  std::string entry = "main";
  std::string profile = "spirv_1_5";
  SlangFloatingPointMode fp_mode = SLANG_FLOATING_POINT_MODE_DEFAULT;
  bool keep_local_size_id = false;   // skip post-pass 2 (diagnostics)
  bool keep_source_language = false; // skip post-pass 1 (diagnostics)
  std::string var, output, depfile, spv, source;
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "slang_compile: " << why << "\n"
            << "usage: slang_compile [-I DIR]... [-D NAME[=VALUE]]... [--entry NAME] [--profile spirv_1_5]\n"
            << "                     [--fp-mode default|fast|precise] [--keep-local-size-id] [--keep-source-language]\n"
            << "                     --vn VAR -o OUT.h [--depfile OUT.d] [--spv OUT.spv] SOURCE.slang\n";
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const std::string& flag) -> std::string {
      if (a.size() > flag.size() && a.compare(0, flag.size(), flag) == 0 && flag.size() == 2)
        return a.substr(2);  // -IDIR, -DNAME
      if (i + 1 >= argc) usage("missing value after " + a);
      return argv[++i];
    };
    if (a.rfind("-I", 0) == 0) {
      o.includes.push_back(value("-I"));
    } else if (a.rfind("-D", 0) == 0) {
      const std::string d = value("-D");
      const auto eq = d.find('=');
      o.defines.emplace_back(d.substr(0, eq), eq == std::string::npos ? "1" : d.substr(eq + 1));
    } else if (a == "--entry") {
      o.entry = value(a);
    } else if (a == "--profile") {
      o.profile = value(a);
    } else if (a == "--fp-mode") {
      const std::string m = value(a);
      if (m == "default") o.fp_mode = SLANG_FLOATING_POINT_MODE_DEFAULT;
      else if (m == "fast") o.fp_mode = SLANG_FLOATING_POINT_MODE_FAST;
      else if (m == "precise") o.fp_mode = SLANG_FLOATING_POINT_MODE_PRECISE;
      else usage("--fp-mode takes default, fast or precise");
    } else if (a == "--keep-local-size-id") {
      o.keep_local_size_id = true;
    } else if (a == "--keep-source-language") {
      o.keep_source_language = true;
    } else if (a == "--vn") {
      o.var = value(a);
    } else if (a == "-o") {
      o.output = value(a);
    } else if (a == "--depfile") {
      o.depfile = value(a);
    } else if (a == "--spv") {
      o.spv = value(a);
    } else if (!a.empty() && a[0] == '-') {
      usage("unknown option " + a);
    } else {
      if (!o.source.empty()) usage("more than one source file");
      o.source = a;
    }
  }
  if (o.source.empty()) usage("no source file");
  if (o.var.empty()) usage("--vn is required");
  if (o.output.empty()) usage("-o is required");
  return o;
}

// Prints Slang's diagnostics (warnings included), if any.
void print(slang::IBlob* diagnostics) {
  if (diagnostics && diagnostics->getBufferSize() > 0)
    std::cerr << std::string(static_cast<const char*>(diagnostics->getBufferPointer()), diagnostics->getBufferSize());
}

[[noreturn]] void fail(const std::string& what, SlangResult result, slang::IBlob* diagnostics = nullptr) {
  print(diagnostics);
  std::cerr << "slang_compile: " << what << " failed (SlangResult 0x" << std::hex << static_cast<std::uint32_t>(result)
            << std::dec << ")";
  if (const char* internal = slang_getLastInternalErrorMessage(); internal && *internal)
    std::cerr << ": " << internal;
  std::cerr << "\n";
  std::exit(1);
}

// Make-style escaping of a path in a depfile.
std::string dep_escape(const std::string& path) {
  std::string out;
  for (char c : path) {
    if (c == ' ' || c == '#') out += '\\';
    if (c == '$') out += '$';
    out += c;
  }
  return out;
}

// Writes `text` to `path` through a temporary file, so an interrupted build
// never leaves a truncated header behind.
void write_file(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) {
      std::cerr << "slang_compile: cannot write " << tmp << "\n";
      std::exit(1);
    }
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  namespace fs = std::filesystem;
  const fs::path source = fs::absolute(o.source);

  Ref<slang::IGlobalSession> global;
  if (SlangResult r = slang::createGlobalSession(global.put()); SLANG_FAILED(r)) fail("createGlobalSession", r);

  slang::TargetDesc target;
  target.format = SLANG_SPIRV;
  target.profile = global->findProfile(o.profile.c_str());
  if (target.profile == SLANG_PROFILE_UNKNOWN) usage("unknown profile " + o.profile);
  target.floatingPointMode = o.fp_mode;
  // SPIR-V straight from Slang's own back end (no glslang pass-through).
  std::vector<slang::CompilerOptionEntry> target_options(2);
  target_options[0].name = slang::CompilerOptionName::EmitSpirvDirectly;
  target_options[0].value.intValue0 = 1;
  target_options[1].name = slang::CompilerOptionName::Optimization;
  target_options[1].value.intValue0 = SLANG_OPTIMIZATION_LEVEL_DEFAULT;
  target.compilerOptionEntries = target_options.data();
  target.compilerOptionEntryCount = static_cast<std::uint32_t>(target_options.size());

  // The source's own directory first, as `#include "..."` would expect.
  std::vector<std::string> search_storage{source.parent_path().string()};
  for (const auto& dir : o.includes) search_storage.push_back(fs::absolute(dir).string());
  std::vector<const char*> search_paths;
  for (const auto& s : search_storage) search_paths.push_back(s.c_str());
  std::vector<slang::PreprocessorMacroDesc> macros;
  for (const auto& [name, value] : o.defines) macros.push_back({name.c_str(), value.c_str()});

  slang::SessionDesc session_desc;
  session_desc.targets = &target;
  session_desc.targetCount = 1;
  session_desc.searchPaths = search_paths.data();
  session_desc.searchPathCount = static_cast<SlangInt>(search_paths.size());
  session_desc.preprocessorMacros = macros.empty() ? nullptr : macros.data();
  session_desc.preprocessorMacroCount = static_cast<SlangInt>(macros.size());
  // std430-style storage buffers as in GLSL (the default for SPIR-V), plain
  // column-major matrices (unused by the kernels).
  session_desc.defaultMatrixLayoutMode = SLANG_MATRIX_LAYOUT_COLUMN_MAJOR;
  // The profile fixes the SPIR-V version; the SPIR-V capabilities follow from
  // what the code uses (subgroup operations, shader clock), as with glslang.
  // Slang reports each such addition as warning 41012 ("profile implicitly
  // upgraded"); that is the intended behaviour here, so it stays quiet.
  slang::CompilerOptionEntry session_options[1];
  session_options[0].name = slang::CompilerOptionName::DisableWarning;
  session_options[0].value.kind = slang::CompilerOptionValueKind::String;
  session_options[0].value.stringValue0 = "41012";
  session_desc.compilerOptionEntries = session_options;
  session_desc.compilerOptionEntryCount = 1;

  Ref<slang::ISession> session;
  if (SlangResult r = global->createSession(session_desc, session.put()); SLANG_FAILED(r)) fail("createSession", r);

  // loadModule resolves a module by name along the search paths; loading by
  // path makes the given file the module whatever its directory.
  Ref<slang::IBlob> diagnostics;
  slang::IModule* module = session->loadModule(source.string().c_str(), diagnostics.put());
  print(diagnostics.get());
  if (!module) fail("loading " + source.string(), SLANG_FAIL);

  Ref<slang::IEntryPoint> entry;
  if (SlangResult r = module->findEntryPointByName(o.entry.c_str(), entry.put()); SLANG_FAILED(r)) {
    // Not marked [shader("compute")]: check it as a compute entry point.
    diagnostics.reset();
    if (SlangResult r2 = module->findAndCheckEntryPoint(o.entry.c_str(), SLANG_STAGE_COMPUTE, entry.put(),
                                                         diagnostics.put());
        SLANG_FAILED(r2))
      fail("finding entry point '" + o.entry + "'", r2, diagnostics.get());
    (void)r;
  }

  slang::IComponentType* parts[] = {module, entry.get()};
  Ref<slang::IComponentType> composite;
  diagnostics.reset();
  if (SlangResult r = session->createCompositeComponentType(parts, 2, composite.put(), diagnostics.put());
      SLANG_FAILED(r))
    fail("composing the program", r, diagnostics.get());
  print(diagnostics.get());

  Ref<slang::IComponentType> linked;
  diagnostics.reset();
  if (SlangResult r = composite->link(linked.put(), diagnostics.put()); SLANG_FAILED(r))
    fail("linking", r, diagnostics.get());
  print(diagnostics.get());

  Ref<slang::IBlob> code;
  diagnostics.reset();
  if (SlangResult r = linked->getEntryPointCode(0, 0, code.put(), diagnostics.put()); SLANG_FAILED(r))
    fail("generating SPIR-V", r, diagnostics.get());
  print(diagnostics.get());

  const auto* raw = static_cast<const std::uint32_t*>(code->getBufferPointer());
  if (code->getBufferSize() % 4 != 0 || code->getBufferSize() < 20 || raw[0] != 0x07230203u) {
    std::cerr << "slang_compile: the generated code is not SPIR-V\n";
    return 1;
  }
  std::vector<std::uint32_t> words(raw, raw + code->getBufferSize() / 4);
  try {
    if (!o.keep_source_language) spirv_post_pass::patch_source_language(words);
    if (!o.keep_local_size_id) spirv_post_pass::rewrite_local_size_id(words);
  } catch (const std::runtime_error& e) {
    std::cerr << "slang_compile: " << source.string() << ": " << e.what() << "\n";
    return 1;
  }
  const std::size_t count = words.size();

  // The header, formatted like glslang's --vn output.
  std::ostringstream h;
  h << "// Generated by slang_compile from " << source.string() << " (Slang " << global->getBuildTagString()
    << ", profile " << o.profile << "). Do not edit.\n";
  h << "#pragma once\n#include <stdint.h>\n\n";
  h << "const uint32_t " << o.var << "[] = {\n";
  h << std::hex << std::setfill('0');
  for (std::size_t i = 0; i < count; ++i) {
    h << (i % 8 == 0 ? "\t" : " ") << "0x" << std::setw(8) << words[i] << (i + 1 < count ? "," : "");
    if (i % 8 == 7 || i + 1 == count) h << "\n";
  }
  h << "};\n";
  write_file(o.output, h.str());

  if (!o.spv.empty()) {
    std::ofstream spv(o.spv, std::ios::binary);
    spv.write(reinterpret_cast<const char*>(words.data()), static_cast<std::streamsize>(4 * words.size()));
  }

  if (!o.depfile.empty()) {
    std::set<std::string> deps{source.string()};
    for (SlangInt m = 0; m < session->getLoadedModuleCount(); ++m) {
      slang::IModule* loaded = session->getLoadedModule(m);
      for (SlangInt32 i = 0; i < loaded->getDependencyFileCount(); ++i) {
        const char* path = loaded->getDependencyFilePath(i);
        if (!path || !*path) continue;
        std::error_code ec;
        const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
        // Only files on disk: the core module's entries are not paths.
        if (!ec && fs::is_regular_file(p)) deps.insert(p.string());
      }
    }
    std::ostringstream d;
    d << dep_escape(o.output) << ":";
    for (const auto& dep : deps) d << " \\\n  " << dep_escape(dep);
    d << "\n";
    write_file(o.depfile, d.str());
  }
  return 0;
}
