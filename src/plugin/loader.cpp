// Plugin loading with dlopen (POSIX). See loader.hpp.
#include "plugin/loader.hpp"

#include <dlfcn.h>
#include <elf.h>

#include <algorithm>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>

#include "plugin/theatergen_plugin.hpp"

namespace tg {
namespace fs = std::filesystem;

std::vector<fs::path> pluginDirs(const std::vector<fs::path>& given, const fs::path& exeDir) {
  std::vector<fs::path> out;
  auto add = [&](const fs::path& p) {
    if (p.empty()) return;
    const fs::path n = fs::absolute(p).lexically_normal();
    if (std::find(out.begin(), out.end(), n) == out.end()) out.push_back(n);
  };
  for (const auto& g : given) add(g);
  if (const char* env = std::getenv("THEATERGEN_PLUGIN_PATH")) {
    const std::string s = env;
    std::size_t start = 0;
    while (start <= s.size()) {
      std::size_t end = s.find(':', start);
      if (end == std::string::npos) end = s.size();
      add(s.substr(start, end - start));
      start = end + 1;
    }
  }
  if (!exeDir.empty()) add(exeDir / ".." / "lib" / "theatergen" / "plugins");
  return out;
}

namespace {
class Collector : public PluginRegistrar {
 public:
  void addOperation(OperationDef def) override { defs.push_back(std::move(def)); }
  std::vector<OperationDef> defs;
};

std::nullopt_t fail(std::string& problem, const char* why) {
  problem = why;
  return std::nullopt;
}

// The plugin's API note, read from the section headers of its ELF file (no dlopen: nothing of it
// runs). Empty with `problem` set when the file is not an ELF file of this byte order, or has no
// valid note.
template <class Ehdr, class Shdr>
std::optional<TheatergenPluginApiNote> readNote(std::ifstream& in, std::string& problem) {
  Ehdr eh{};
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(&eh), sizeof eh)) return fail(problem, "it is too short for an ELF file");
  if (eh.e_shoff == 0 || eh.e_shentsize != sizeof(Shdr)) return fail(problem, "its ELF file has no section headers");
  const auto header = [&](std::size_t i, Shdr& sh) {
    in.seekg(static_cast<std::streamoff>(eh.e_shoff + i * sizeof(Shdr)));
    return static_cast<bool>(in.read(reinterpret_cast<char*>(&sh), sizeof sh));
  };
  Shdr first{};
  if (!header(0, first)) return fail(problem, "its ELF section headers are cut short");
  const std::size_t count = eh.e_shnum != 0 ? eh.e_shnum : static_cast<std::size_t>(first.sh_size);  // SHN_UNDEF: count in section 0
  const std::size_t names = eh.e_shstrndx != SHN_XINDEX ? eh.e_shstrndx : static_cast<std::size_t>(first.sh_link);
  if (count > 65536 * 16 || names >= count) return fail(problem, "its ELF section headers are damaged");
  Shdr strtab{};
  if (!header(names, strtab) || strtab.sh_size > (std::size_t(1) << 24)) return fail(problem, "its ELF section names are damaged");
  std::string table(static_cast<std::size_t>(strtab.sh_size), '\0');
  in.seekg(static_cast<std::streamoff>(strtab.sh_offset));
  if (!in.read(table.data(), static_cast<std::streamsize>(table.size()))) return fail(problem, "its ELF section names are cut short");
  for (std::size_t i = 1; i < count; ++i) {
    Shdr sh{};
    if (!header(i, sh)) return fail(problem, "its ELF section headers are cut short");
    if (sh.sh_name >= table.size() || std::strcmp(table.c_str() + sh.sh_name, THEATERGEN_PLUGIN_SECTION) != 0) continue;
    TheatergenPluginApiNote note{};
    if (sh.sh_type != SHT_PROGBITS || sh.sh_size != sizeof note)
      return fail(problem, "its " THEATERGEN_PLUGIN_SECTION " section is not a theatergen API note");
    in.seekg(static_cast<std::streamoff>(sh.sh_offset));
    if (!in.read(reinterpret_cast<char*>(&note), sizeof note) || std::strncmp(note.magic, THEATERGEN_PLUGIN_MAGIC, sizeof note.magic) != 0)
      return fail(problem, "its " THEATERGEN_PLUGIN_SECTION " section is not a theatergen API note");
    return note;
  }
  return fail(problem, "it has no " THEATERGEN_PLUGIN_SECTION " section (the API note THEATERGEN_PLUGIN puts there)");
}

std::optional<TheatergenPluginApiNote> readApiNote(const fs::path& file, std::string& problem) {
  std::ifstream in(file, std::ios::binary);
  unsigned char ident[EI_NIDENT] = {};
  if (!in.read(reinterpret_cast<char*>(ident), EI_NIDENT) || std::memcmp(ident, ELFMAG, SELFMAG) != 0)
    return fail(problem, "it is not an ELF shared library");
  const unsigned char native = std::endian::native == std::endian::little ? ELFDATA2LSB : ELFDATA2MSB;
  if (ident[EI_DATA] != native) return fail(problem, "it is an ELF file of the other byte order");
  if (ident[EI_CLASS] == ELFCLASS64) return readNote<Elf64_Ehdr, Elf64_Shdr>(in, problem);
  if (ident[EI_CLASS] == ELFCLASS32) return readNote<Elf32_Ehdr, Elf32_Shdr>(in, problem);
  return fail(problem, "it is an ELF file of an unknown class");
}

std::vector<std::string> namesOf(const OperationSignature& s) {
  std::vector<std::string> n{s.name};
  n.insert(n.end(), s.aliases.begin(), s.aliases.end());
  return n;
}
}  // namespace

std::vector<LoadedPlugin> loadPlugins(const std::vector<fs::path>& dirs, const std::vector<fs::path>& explicitDirs,
                                      OperationRegistry& registry, Diagnostics& diags) {
  std::vector<LoadedPlugin> loaded;
  auto refuse = [&](const fs::path& file, const std::string& message, const std::string& hint) {
    diags.add(Diagnostic{Severity::Warning, file.string(), {}, {}, "plugin refused: " + message, hint});
  };
  for (const auto& dir : dirs) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
      const bool given = std::any_of(explicitDirs.begin(), explicitDirs.end(),
                                     [&](const fs::path& p) { return fs::absolute(p).lexically_normal() == dir; });
      if (given) diags.add(Diagnostic{Severity::Warning, dir.string(), {}, {}, "plugin folder not found", "check --plugins / THEATERGEN_PLUGIN_PATH"});
      continue;
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.is_regular_file(ec) && e.path().extension() == ".so") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& file : files) {
      if (std::any_of(loaded.begin(), loaded.end(), [&](const LoadedPlugin& p) { return fs::equivalent(p.file, file, ec); })) continue;
      // The API note first, from the file: a plugin of another version is never loaded, so none of
      // its code runs (not even its static constructors).
      std::string problem;
      const auto note = readApiNote(file, problem);
      const std::string expected = "this theatergen has API version " + std::to_string(THEATERGEN_PLUGIN_API_VERSION);
      if (!note) {
        refuse(file, problem + "; " + expected + ". It was not loaded",
               "build it with THEATERGEN_PLUGIN(name, version, register) of this theatergen's src/plugin/theatergen_plugin.hpp");
        continue;
      }
      if (note->apiVersion != THEATERGEN_PLUGIN_API_VERSION) {
        refuse(file, "it was built for plugin API version " + std::to_string(note->apiVersion) + ", " + expected + ". It was not loaded",
               "rebuild the plugin against this theatergen's src/plugin/theatergen_plugin.hpp");
        continue;
      }
      if (note->operationDefSize != sizeof(OperationDef)) {
        refuse(file, "its OperationDef is " + std::to_string(note->operationDefSize) + " bytes, this theatergen's is " +
                         std::to_string(sizeof(OperationDef)) + " (built with another compiler or standard library?). It was not loaded",
               "rebuild it with the compiler and headers theatergen was built with");
        continue;
      }
      void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!handle) {
        const char* why = ::dlerror();
        refuse(file, std::string("cannot load it: ") + (why ? why : "unknown error"), "rebuild it against this theatergen");
        continue;
      }
      using Entry = const TheatergenPluginInfo* (*)();
      void* sym = ::dlsym(handle, THEATERGEN_PLUGIN_ENTRY);
      if (!sym) {
        refuse(file, "it exports no " THEATERGEN_PLUGIN_ENTRY "() entry", "define it with THEATERGEN_PLUGIN(name, version, register) (docs/plugins.md)");
        ::dlclose(handle);
        continue;
      }
      Entry entry;
      static_assert(sizeof(entry) == sizeof(sym));
      std::memcpy(&entry, &sym, sizeof sym);  // POSIX: object pointer to function pointer
      const TheatergenPluginInfo* info = entry();
      if (!info || info->apiVersion != THEATERGEN_PLUGIN_API_VERSION) {
        refuse(file,
               "it was built for plugin API version " + std::to_string(info ? info->apiVersion : -1) + ", this theatergen has API version " +
                   std::to_string(THEATERGEN_PLUGIN_API_VERSION),
               "rebuild the plugin against this theatergen's src/plugin/theatergen_plugin.hpp");
        ::dlclose(handle);
        continue;
      }
      if (info->operationDefSize != sizeof(OperationDef)) {
        refuse(file, "its OperationDef is " + std::to_string(info->operationDefSize) + " bytes, this theatergen's is " +
                         std::to_string(sizeof(OperationDef)) + " (built with another compiler or standard library?)",
               "rebuild it with the compiler and headers theatergen was built with");
        ::dlclose(handle);
        continue;
      }
      Collector c;
      try {
        if (info->registerAll) info->registerAll(c);
      } catch (const std::exception& e) {
        refuse(file, std::string("its registration failed: ") + e.what(), {});
        continue;  // its code may be referenced by what it threw: keep it loaded
      }
      std::string clash;
      std::vector<std::string> mine;
      for (const auto& d : c.defs) {
        for (const auto& n : namesOf(d.signature)) {
          if (const OperationDef* other = registry.find(n); other && clash.empty())
            clash = "its operation '" + d.signature.name + "' uses the name '" + n + "', already taken by operation '" + other->signature.name + "'";
          if (std::find(mine.begin(), mine.end(), n) != mine.end() && clash.empty())
            clash = "it declares the name '" + n + "' twice";
          mine.push_back(n);
        }
        if (d.signature.name.empty() || !d.run) clash = "it declares an operation without a name or a run function";
      }
      if (!clash.empty()) {
        refuse(file, clash, "rename the plugin's operation");
        continue;
      }
      LoadedPlugin lp{file, info->name ? info->name : file.stem().string(), info->version ? info->version : "", {}};
      for (auto& d : c.defs) {
        lp.operations.push_back(d.signature.name);
        registry.add(std::move(d));
      }
      loaded.push_back(std::move(lp));
    }
  }
  return loaded;
}

}  // namespace tg
