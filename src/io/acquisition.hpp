#pragma once
// One acquisition as every source reader (local GDAL/OGR, LAS, geoserver) gets it from the reader
// table in sources.cpp. Internal to src/io; no GDAL here, so io/ows.hpp can include it.
#include <optional>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "geo/extent.hpp"
#include "scene/scene.hpp"

namespace tg::io {

struct Acquisition {
  const AcquisitionDecl& decl;
  const SourceDecl& source;
  std::string label;           // "acquisition 'a' of source 's' (path)", geoserver "(WMS url)"
  std::optional<Extent> bbox;  // the Populate bbox, checked once: finite, xmin < xmax, ymin < ymax
  Diagnostics* diags = nullptr;  // the readers' warnings (dropped rows, NoData sentinels...); none: dropped
};

// Throws a tg::Error for one acquisition: `pointer` and `id`, "<label>: <message>", `hint`.
[[noreturn]] void failAcquisition(const std::string& pointer, const std::string& id, const std::string& label,
                                  const std::string& message, const std::string& hint = {});

// The acquisition's args over its source's (the source's args that `specs` knows, by name or
// alias, are defaults for every acquisition of it), validated against `specs` with defaults
// filled in. Throws every problem found, at the acquisition's "/args" pointer.
Args acquisitionArgs(const Acquisition& acquisition, const std::vector<OptionSpec>& specs);

}  // namespace tg::io
