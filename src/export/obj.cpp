// Wavefront OBJ writer (export/obj.hpp). Written directly rather than through OpenSceneGraph's
// obj plugin: the format is a few text statements, and this way OBJ does not depend on OSG (whose
// writer also has no say in the axes, the group names or the texture files).
#include "export/obj.hpp"

#include <array>
#include <charconv>
#include <set>

#include "core/diagnostics.hpp"

namespace tg {
namespace {

// Appends the shortest decimal that reads back as exactly `v`.
void put(std::string& s, float v) {
  if (v == 0.0f) v = 0.0f;  // no "-0" (a negated zero north)
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  s.append(buf.data(), r.ptr);
}

void put3(std::string& s, const char* tag, float a, float b, float c) {
  s += tag;
  s += ' ';
  put(s, a);
  s += ' ';
  put(s, b);
  s += ' ';
  put(s, c);
  s += '\n';
}

// The materials' names, one per mesh, unique.
std::vector<std::string> materialNames(const Model& model) {
  std::vector<std::string> names;
  std::set<std::string> taken;
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    const Mesh& m = model.meshes[i];
    const std::string base = safeName(m.name.empty() ? groupName(m.role) + "_" + std::to_string(i) : m.name);
    std::string n = base;
    for (int k = 1; taken.count(n); ++k) n = base + "_" + std::to_string(k);
    taken.insert(n);
    names.push_back(n);
  }
  return names;
}

void writeMtl(const Model& model, const std::vector<std::string>& names, const std::vector<int>& textureOf,
              const std::vector<TextureFile>& files, const std::filesystem::path& path, Publish publish) {
  std::string s = "# theatergen materials\n";
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    const Mesh& m = model.meshes[i];
    const Rgb c = textureOf[i] >= 0 ? Rgb{} : roleColour(m.role);
    s += "\nnewmtl " + names[i] + "\n";
    put3(s, "Ka", c.r, c.g, c.b);
    put3(s, "Kd", c.r, c.g, c.b);
    s += "Ks 0 0 0\nd 1\nillum 1\n";
    if (textureOf[i] >= 0) s += "map_Kd " + files[static_cast<std::size_t>(textureOf[i])].path.filename().string() + "\n";
  }
  AtomicFile out(path, publish);
  out.stream() << s;
  out.commit();
}

}  // namespace

ObjReport writeObj(const Model& model, const std::filesystem::path& path, const ObjOptions& options) {
  const std::string what = "OBJ '" + path.string() + "'";
  if (model.meshes.empty()) throw Error("cannot write " + what + ": the model has no mesh");
  for (std::size_t i = 0; i < model.meshes.size(); ++i) checkWritableMesh(model.meshes[i], i, what);
  ObjReport rep;
  rep.obj = path;
  rep.mtl = std::filesystem::path(path).replace_extension(".mtl");
  const std::string stem = path.stem().string();
  const std::vector<int> textureOf = writeTextureFiles(model, path.parent_path(), stem, options.textures, rep.textures);
  const std::vector<std::string> names = materialNames(model);
  writeMtl(model, names, textureOf, rep.textures, rep.mtl, options.publish);

  AtomicFile out(path, options.publish);
  std::ostream& os = out.stream();
  std::string s;
  // the text goes out in blocks of about 1 MiB: nothing the size of the model is held
  auto flush = [&] {
    if (s.size() < (1u << 20)) return;
    os << s;
    s.clear();
  };
  for (const auto& h : options.header) s += "# " + h + "\n";
  s += "mtllib " + rep.mtl.filename().string() + "\n";
  std::size_t base = 1, baseUv = 1, baseN = 1;  // OBJ indices start at 1, across the whole file
  std::string object;
  for (std::size_t mi = 0; mi < model.meshes.size(); ++mi) {
    const Mesh& m = model.meshes[mi];
    if (groupName(m.role) != object) {
      object = groupName(m.role);
      s += "o " + object + "\n";
    }
    s += "g " + names[mi] + "\nusemtl " + names[mi] + "\n";
    const std::size_t nv = m.vertexCount();
    for (std::size_t v = 0; v < nv; ++v) {
      put3(s, "v", m.positions[3 * v], m.positions[3 * v + 2], -m.positions[3 * v + 1]);
      flush();
    }
    const bool uv = textureOf[mi] >= 0, n = !m.normals.empty();
    if (uv)
      for (std::size_t v = 0; v < nv; ++v) {
        s += "vt ";
        put(s, m.uvs[2 * v]);
        s += ' ';
        put(s, 1.0f - m.uvs[2 * v + 1]);
        s += '\n';
      }
    if (n)
      for (std::size_t v = 0; v < nv; ++v) {
        put3(s, "vn", m.normals[3 * v], m.normals[3 * v + 2], -m.normals[3 * v + 1]);
        flush();
      }
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      s += 'f';
      for (int k = 0; k < 3; ++k) {
        const std::size_t i = m.indices[t + static_cast<std::size_t>(k)];
        s += ' ' + std::to_string(base + i);
        if (uv || n) s += '/';
        if (uv) s += std::to_string(baseUv + i);
        if (n) s += '/' + std::to_string(baseN + i);
      }
      s += '\n';
      flush();
    }
    for (std::size_t l = 0; l + 1 < m.lines.size(); l += 2)
      s += "l " + std::to_string(base + m.lines[l]) + ' ' + std::to_string(base + m.lines[l + 1]) + '\n';
    base += nv;
    if (uv) baseUv += nv;
    if (n) baseN += nv;
    rep.triangles += m.triangleCount();
    rep.vertices += nv;
    rep.lines += m.lines.size() / 2;
    os << s;
    s.clear();
  }
  os << s;
  out.commit();
  return rep;
}

}  // namespace tg
