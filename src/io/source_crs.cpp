#include "io/source_crs.hpp"

#include "core/diagnostics.hpp"

namespace tg::io {

std::string crsLabel(const Crs& c) {
  if (c.empty()) return "no CRS";
  if (auto e = c.epsgCode()) return *e + " (" + c.name() + ")";
  return c.name();
}

Crs declaredSourceCrs(const SourceDecl& s, const std::string& key) {
  const std::string& text = key == "override_crs" ? s.overrideCrs : s.crs;
  if (text.empty()) return {};
  std::string why;
  auto c = Crs::tryFromUser(text, &why);
  if (!c)
    throw Error(Diagnostic{Severity::Error, s.path.string(), s.pointer + "/" + key, s.id,
                           "source '" + s.id + "': unknown " + key + " '" + text.substr(0, 200) + "': " + why,
                           "use an authority code such as \"EPSG:27700\", a WKT string or a PROJ string"});
  return *c;
}

SourceCrs resolveSourceCrs(const SourceDecl& s, const Crs& file) {
  SourceCrs out;
  if (Crs forced = declaredSourceCrs(s, "override_crs"); !forced.empty()) {
    out.crs = std::move(forced);
    out.declared = out.overridden = true;
    out.text = s.overrideCrs;
    return out;
  }
  const Crs declared = declaredSourceCrs(s, "crs");
  if (declared.empty() || (!file.empty() && !declared.equivalentTo(file))) {
    out.crs = file;
    if (!declared.empty()) {
      out.conflict = "Crs.Conflict: source '" + s.id + "' declares \"crs\": " + crsLabel(declared) + " but its file '" +
                     s.path.filename().string() + "' says " + crsLabel(file) + ": the file's " + crsLabel(file) + " is used";
      out.hint = "write \"override_crs\": \"" + s.crs + "\" instead of \"crs\" to force the declared CRS, or drop \"crs\"";
    }
    return out;
  }
  out.crs = declared;  // the file has none, or agrees (a compound declaration adds its heights' datum)
  out.declared = true;
  out.text = s.crs;
  return out;
}

}  // namespace tg::io
