// A plugin that claims another API version: theatergen must refuse it without loading it. Its
// static constructor appends to the file $TG_PLUGIN_MARKER: a test that finds the file knows the
// plugin was loaded (dlopen runs constructors before any entry is called).
#include <cstdio>
#include <cstdlib>

#include "plugin/theatergen_plugin.hpp"

namespace {
void registerAll(tg::PluginRegistrar&) { __builtin_trap(); }  // must never run

__attribute__((constructor)) void markLoaded() {
  if (const char* marker = std::getenv("TG_PLUGIN_MARKER"))
    if (std::FILE* f = std::fopen(marker, "a")) {
      std::fputs("theatergen_wrong_version was loaded\n", f);
      std::fclose(f);
    }
}
}  // namespace

THEATERGEN_PLUGIN_FOR_API("wrong", "0", registerAll, THEATERGEN_PLUGIN_API_VERSION + 998)
