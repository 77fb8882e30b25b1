// COLLADA 1.4.1 writer (export/collada.hpp; COLLADA 1.4.1 specification, chapters 5 "Core
// elements" and 8 "FX reference", profile_COMMON).
//
// Why not OpenSceneGraph's dae plugin (tried first, the issue asked for it): Debian 12's
// osgdb_dae (OSG 3.6.5 on collada-dom 2.5) returns success from writeNode but never opens the
// file (`osgconv box.osgt box.dae` prints "Data written" and writes nothing; strace shows no
// open). OSG tests collada-dom's DAE::write result as a bool, while collada-dom 2.5 returns an
// error code (DAE_OK = 0), so the failure reads as success. The subset needed here (triangles,
// lines, one texture or colour per material, a node tree) is plain XML; OSG's dae *reader* does
// work and the tests read these files back with it.
#include "export/collada.hpp"

#include <array>
#include <charconv>
#include <set>

#include "core/diagnostics.hpp"

#ifndef TG_VERSION
#define TG_VERSION "unknown"
#endif

namespace tg {
namespace {

void put(std::string& s, float v) {
  if (v == 0.0f) v = 0.0f;  // no "-0" (a negated zero north)
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  s.append(buf.data(), r.ptr);
}

// Sends `s` to `os` once it holds about 1 MiB: nothing the size of the model is held.
void flush(std::string& s, std::ostream& os) {
  if (s.size() < (1u << 20)) return;
  os << s;
  s.clear();
}

// A <source> of `n` elements of `stride` floats produced by `at(i, k)`.
template <class F>
void source(std::string& s, std::ostream& os, const std::string& id, std::size_t n, int stride, const char* params, F at) {
  s += "        <source id=\"" + id + "\">\n          <float_array id=\"" + id + "-array\" count=\"" + std::to_string(n * static_cast<std::size_t>(stride)) + "\">";
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < stride; ++k) {
      if (i + static_cast<std::size_t>(k) > 0) s += ' ';
      put(s, at(i, k));
      flush(s, os);
    }
  s += "</float_array>\n          <technique_common>\n            <accessor source=\"#" + id + "-array\" count=\"" + std::to_string(n) +
       "\" stride=\"" + std::to_string(stride) + "\">";
  for (const char* p = params; *p; ++p) s += std::string("<param name=\"") + *p + "\" type=\"float\"/>";
  s += "</accessor>\n          </technique_common>\n        </source>\n";
}

std::string effects(const Model& model, const std::vector<int>& textureOf, const std::vector<TextureFile>& files) {
  std::string s = "  <library_images>\n";
  for (std::size_t t = 0; t < files.size(); ++t)
    s += "    <image id=\"image" + std::to_string(t) + "\" name=\"" + files[t].path.stem().string() + "\"><init_from>" +
         files[t].path.filename().string() + "</init_from></image>\n";
  s += "  </library_images>\n  <library_effects>\n";
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    const std::string id = "effect" + std::to_string(i);
    s += "    <effect id=\"" + id + "\">\n      <profile_COMMON>\n";
    std::string diffuse;
    if (textureOf[i] >= 0) {
      const std::string img = "image" + std::to_string(textureOf[i]);
      s += "        <newparam sid=\"" + img + "-surface\"><surface type=\"2D\"><init_from>" + img + "</init_from></surface></newparam>\n";
      s += "        <newparam sid=\"" + img + "-sampler\"><sampler2D><source>" + img +
           "-surface</source><wrap_s>CLAMP</wrap_s><wrap_t>CLAMP</wrap_t><minfilter>LINEAR_MIPMAP_LINEAR</minfilter>"
           "<magfilter>LINEAR</magfilter></sampler2D></newparam>\n";
      diffuse = "<texture texture=\"" + img + "-sampler\" texcoord=\"UVSET0\"/>";
    } else {
      const Rgb c = roleColour(model.meshes[i].role);
      diffuse = "<color>";
      put(diffuse, c.r);
      diffuse += ' ';
      put(diffuse, c.g);
      diffuse += ' ';
      put(diffuse, c.b);
      diffuse += " 1</color>";
    }
    s += "        <technique sid=\"common\"><lambert><diffuse>" + diffuse + "</diffuse></lambert></technique>\n      </profile_COMMON>\n    </effect>\n";
  }
  s += "  </library_effects>\n  <library_materials>\n";
  for (std::size_t i = 0; i < model.meshes.size(); ++i)
    s += "    <material id=\"material" + std::to_string(i) + "\"><instance_effect url=\"#effect" + std::to_string(i) + "\"/></material>\n";
  s += "  </library_materials>\n";
  return s;
}

void geometry(std::string& s, std::ostream& os, const Mesh& m, std::size_t i, bool textured) {
  const std::string g = "geometry" + std::to_string(i);
  const std::size_t nv = m.vertexCount();
  s += "    <geometry id=\"" + g + "\" name=\"" + safeName(m.name.empty() ? "mesh_" + std::to_string(i) : m.name) + "\">\n      <mesh>\n";
  source(s, os, g + "-positions", nv, 3, "XYZ", [&](std::size_t v, int k) { return m.positions[3 * v + static_cast<std::size_t>(k)]; });
  const bool normals = !m.normals.empty();
  if (normals) source(s, os, g + "-normals", nv, 3, "XYZ", [&](std::size_t v, int k) { return m.normals[3 * v + static_cast<std::size_t>(k)]; });
  if (textured)
    source(s, os, g + "-uvs", nv, 2, "ST", [&](std::size_t v, int k) { return k == 0 ? m.uvs[2 * v] : 1.0f - m.uvs[2 * v + 1]; });
  s += "        <vertices id=\"" + g + "-vertices\"><input semantic=\"POSITION\" source=\"#" + g + "-positions\"/></vertices>\n";
  std::string inputs = "<input semantic=\"VERTEX\" source=\"#" + g + "-vertices\" offset=\"0\"/>";
  if (normals) inputs += "<input semantic=\"NORMAL\" source=\"#" + g + "-normals\" offset=\"0\"/>";
  if (textured) inputs += "<input semantic=\"TEXCOORD\" source=\"#" + g + "-uvs\" offset=\"0\" set=\"0\"/>";
  auto indexList = [&](const char* element, const std::vector<std::uint32_t>& idx, std::size_t per) {
    if (idx.empty()) return;
    s += std::string("        <") + element + " material=\"material\" count=\"" + std::to_string(idx.size() / per) + "\">" + inputs + "<p>";
    for (std::size_t k = 0; k < idx.size(); ++k) {
      if (k) s += ' ';
      s += std::to_string(idx[k]);
      flush(s, os);
    }
    s += std::string("</p></") + element + ">\n";
  };
  indexList("triangles", m.indices, 3);
  indexList("lines", m.lines, 2);
  s += "      </mesh>\n    </geometry>\n";
}

}  // namespace

ColladaReport writeCollada(const Model& model, const std::filesystem::path& path, const ColladaOptions& options) {
  const std::string what = "COLLADA '" + path.string() + "'";
  if (model.meshes.empty()) throw Error("cannot write " + what + ": the model has no mesh");
  for (std::size_t i = 0; i < model.meshes.size(); ++i) checkWritableMesh(model.meshes[i], i, what);
  ColladaReport rep;
  rep.file = path;
  const std::vector<int> textureOf = writeTextureFiles(model, path.parent_path(), path.stem().string(), options.textures, rep.textures);

  AtomicFile out(path, options.publish);
  std::ostream& os = out.stream();
  std::string s =
      "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
      "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">\n"
      "  <asset>\n    <contributor><authoring_tool>theatergen " TG_VERSION "</authoring_tool></contributor>\n"
      // fixed dates: the same model gives the same bytes (builds are reproducible)
      "    <created>1970-01-01T00:00:00Z</created>\n    <modified>1970-01-01T00:00:00Z</modified>\n"
      "    <unit name=\"meter\" meter=\"1\"/>\n    <up_axis>Z_UP</up_axis>\n  </asset>\n";
  s += effects(model, textureOf, rep.textures);
  s += "  <library_geometries>\n";
  os << s;
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    s.clear();
    geometry(s, os, model.meshes[i], i, textureOf[i] >= 0);
    os << s;
    rep.triangles += model.meshes[i].triangleCount();
    rep.vertices += model.meshes[i].vertexCount();
  }
  s = "  </library_geometries>\n  <library_visual_scenes>\n    <visual_scene id=\"scene\" name=\"" + safeName(path.stem().string()) + "\">\n";
  std::set<std::string> done;
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    const std::string group = groupName(model.meshes[i].role);
    if (!done.insert(group).second) continue;
    s += "      <node id=\"" + group + "\" name=\"" + group + "\" type=\"NODE\">\n";
    for (std::size_t j = i; j < model.meshes.size(); ++j) {
      const Mesh& m = model.meshes[j];
      if (groupName(m.role) != group) continue;
      const std::string n = std::to_string(j);
      s += "        <node id=\"node" + n + "\" name=\"" + safeName(m.name.empty() ? group + "_" + n : m.name) + "\" type=\"NODE\">"
           "<instance_geometry url=\"#geometry" + n + "\"><bind_material><technique_common><instance_material symbol=\"material\" target=\"#material" +
           n + "\">";
      if (textureOf[j] >= 0) s += "<bind_vertex_input semantic=\"UVSET0\" input_semantic=\"TEXCOORD\" input_set=\"0\"/>";
      s += "</instance_material></technique_common></bind_material></instance_geometry></node>\n";
    }
    s += "      </node>\n";
  }
  s += "    </visual_scene>\n  </library_visual_scenes>\n  <scene><instance_visual_scene url=\"#scene\"/></scene>\n</COLLADA>\n";
  os << s;
  out.commit();
  return rep;
}

}  // namespace tg
