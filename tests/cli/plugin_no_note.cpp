// A plugin without the API note (its entry written by hand, as before the note existed):
// theatergen must refuse it without loading it. Its static constructor appends to the file
// $TG_PLUGIN_MARKER, as plugin_wrong_version.cpp's does.
#include <cstdio>
#include <cstdlib>

#include "plugin/theatergen_plugin.hpp"

namespace {
void registerAll(tg::PluginRegistrar&) { __builtin_trap(); }  // must never run

__attribute__((constructor)) void markLoaded() {
  if (const char* marker = std::getenv("TG_PLUGIN_MARKER"))
    if (std::FILE* f = std::fopen(marker, "a")) {
      std::fputs("theatergen_no_note was loaded\n", f);
      std::fclose(f);
    }
}
}  // namespace

extern "C" __attribute__((visibility("default"))) const TheatergenPluginInfo* theatergen_plugin() {
  static const TheatergenPluginInfo info{THEATERGEN_PLUGIN_API_VERSION, sizeof(tg::OperationDef), "nonote", "0", registerAll};
  return &info;
}
