// The output registry and what every format's write entry point shares (outputs/output.hpp).
#include "outputs/output.hpp"

namespace tg {

OptionSpec unlitOption() {
  return option("unlit", OptionType::Bool,
                "show the textured terrain in the image's own colours (KHR_materials_unlit): an orthophoto already holds its "
                "light and shadows; false = lit by the viewer (PBR) like the other meshes")
      .def(true);
}

OptionSpec compressOption(bool byDefault) {
  return option("compress", OptionType::Bool,
                "quantize the geometry (KHR_mesh_quantization: positions on a power-of-two grid of at most 1/32768 of a tile "
                "side, or 1/65534 of a single file's widest mesh; normals in 8 bits, uvs in 16) and compress it "
                "(EXT_meshopt_compression); both extensions become required: CesiumJS, "
                "three.js and glTFast read them, not every importer does. Feature ids and property tables stay exact; "
                "false = float32 geometry every glTF reader takes")
      .def(byDefault);
}

OptionSpec textureFallbackOption() {
  return option("texture_fallback", OptionType::Bool,
                "with texture_format webp: also embed each texture as JPEG (PNG when it has alpha) for viewers without "
                "EXT_texture_webp, which is then optional; false = WebP alone (smallest files, EXT_texture_webp required)")
      .def(true);
}

std::string OutputContext::what() const { return "output " + signature.format; }

void OutputContext::fail(const std::string& where, const std::string& id, const std::string& message, const std::string& hint) const {
  throw Error(Diagnostic{Severity::Error, {}, decl.pointer + where, id, message, hint});
}

std::string OutputContext::portablePath(const std::filesystem::path& p) const {
  if (!p.is_absolute()) return p.string();  // a URL, or already relative
  const std::filesystem::path folder = std::filesystem::absolute(file).lexically_normal().parent_path();
  const std::filesystem::path rel = p.lexically_normal().lexically_relative(folder);
  if (!rel.empty() && *rel.begin() != "..") return rel.generic_string();
  return p.filename().string();
}

Json OutputContext::lineage() const {
  Json out = Json::object();
  for (const auto& id : decl.data) {
    const DataNode* n = graph.find(id);
    if (!n) continue;
    Json files = Json::array();
    for (const auto& f : n->sourceFiles) files.push_back(portablePath(f));
    Json chain = Json::array();
    chain.push_back(id);
    for (const auto& a : graph.ancestors(id)) chain.push_back(a);
    out[id] = {{"lineage", chain}, {"source_files", files}};
    // The quality measures of every measurable data it is made from (graph/quality.hpp).
    Json quality = Json::object();
    for (const auto& a : chain) {
      const DataNode* an = graph.find(a.get<std::string>());
      if (!an || an->kind == DataKind::Image || an->kind == DataKind::Model) continue;
      const Json& m = eval.quality(an->id);
      if (!m.is_null()) quality[an->id] = m;
    }
    if (!quality.empty()) out[id]["quality"] = quality;
  }
  return out;
}

void OutputRegistry::add(OutputFormatDef def) { defs_.push_back(std::move(def)); }

const OutputFormatDef* OutputRegistry::find(const std::string& format) const {
  for (const auto& d : defs_)
    if (d.signature.format == format) return &d;
  return nullptr;
}

std::vector<OutputSignature> OutputRegistry::signatures() const {
  std::vector<OutputSignature> out;
  for (const auto& d : defs_) out.push_back(d.signature);
  return out;
}

}  // namespace tg
