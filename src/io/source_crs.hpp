#pragma once
// The CRS a local source's data is in (docs/sources.md, "A source's CRS"), after PDAL's
// default_srs / override_srs:
//   "override_crs": always, whatever the file says, without a warning;
//   else the file's own CRS when it has one PROJ reads. "crs" is then a default: when it agrees
//   with the file's (the same horizontal CRS; a compound "crs" such as "EPSG:3946+5720" adds its
//   vertical datum) the declared one is used; when it names another CRS the file's is used and
//   the conflict is a warning (Crs.Conflict) naming both;
//   else "crs"; else none.
// Internal to src/io; no GDAL here.
#include <string>

#include "geo/crs.hpp"
#include "scene/scene.hpp"

namespace tg::io {

struct SourceCrs {
  Crs crs;                  // empty: neither the file nor the declaration gives one
  bool declared = false;    // `crs` comes from the declaration ("crs" or "override_crs")
  bool overridden = false;  // from "override_crs"
  std::string text;         // the declaration as written when `declared`, else empty
  std::string conflict;     // non-empty: the Crs.Conflict warning ("crs" differs from the file's)
  std::string hint;         // how to force the declared one
};

// The declaration's "crs" or "override_crs" (`key`) as a Crs, empty when not written. Throws
// tg::Error at the key's pointer when PROJ cannot read it.
Crs declaredSourceCrs(const SourceDecl& s, const std::string& key);

// `file` is the file's own CRS (empty when it has none, or none PROJ reads).
SourceCrs resolveSourceCrs(const SourceDecl& s, const Crs& file);

// "EPSG:3946" when identified, else the CRS's name.
std::string crsLabel(const Crs& c);

}  // namespace tg::io
