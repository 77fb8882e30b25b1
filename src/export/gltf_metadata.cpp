// EXT_structural_metadata for the glTF writer (see gltf_metadata.hpp).
#include "export/gltf_metadata.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "export/image_encode.hpp"

namespace tg::gltfmeta {

// A metadata identifier (class or property id): ^[a-zA-Z_][a-zA-Z0-9_]*$, unique in `taken`.
std::string metadataId(const std::string& name, std::set<std::string>& taken) {
  std::string id;
  for (char ch : name) {
    const auto u = static_cast<unsigned char>(ch);
    id.push_back(std::isalnum(u) && u < 128 ? ch : '_');
  }
  if (id.empty() || std::isdigit(static_cast<unsigned char>(id[0]))) id.insert(id.begin(), '_');
  std::string unique = id;
  for (int k = 1; taken.count(unique); ++k) unique = id + "_" + std::to_string(k);
  taken.insert(unique);
  return unique;
}

template <class T> void appendBytes(std::vector<std::uint8_t>& out, T v) {
  const auto* b = reinterpret_cast<const std::uint8_t*>(&v);
  out.insert(out.end(), b, b + sizeof(T));  // little-endian, as is every target
}

int MetadataWriter::add(const PropertyTable& t, const ViewFn& addView) {
  const std::string classId = metadataId(t.name.empty() ? "feature" : t.name, classIds);
  Json props = Json::object(), columns = Json::object();
  std::set<std::string> propIds;
  const std::size_t n = t.rows.size();
  auto view = [&](std::vector<std::uint8_t> bytes) {
    blobs.push_back(std::move(bytes));
    return addView(blobs.back());
  };
  for (std::size_t fi = 0; fi < t.fields.size(); ++fi) {
    const Field& field = t.fields[fi];
    const std::string pid = metadataId(field.name, propIds);
    Json def = {{"name", field.name}};
    Json col = Json::object();
    auto cell = [&](std::size_t r) -> const AttributeValue& {
      static const AttributeValue none;
      return fi < t.rows[r].size() ? t.rows[r][fi] : none;
    };
    bool missing = false;
    std::vector<std::uint8_t> bytes;
    if (field.type == Field::Type::Integer) {
      bool fits32 = true;
      for (std::size_t r = 0; r < n; ++r) {
        const auto* v = std::get_if<std::int64_t>(&cell(r));
        if (!v) missing = true;
        else if (*v <= std::numeric_limits<std::int32_t>::min() || *v > std::numeric_limits<std::int32_t>::max()) fits32 = false;
      }
      def["type"] = "SCALAR";
      def["componentType"] = fits32 ? "INT32" : "INT64";
      for (std::size_t r = 0; r < n; ++r) {
        const auto* v = std::get_if<std::int64_t>(&cell(r));
        if (fits32) appendBytes<std::int32_t>(bytes, v ? static_cast<std::int32_t>(*v) : std::numeric_limits<std::int32_t>::min());
        else appendBytes<std::int64_t>(bytes, v ? *v : std::numeric_limits<std::int64_t>::min());
      }
      if (missing) {
        if (fits32) def["noData"] = std::numeric_limits<std::int32_t>::min();
        else def["noData"] = std::numeric_limits<std::int64_t>::min();
      }
    } else if (field.type == Field::Type::Real) {
      def["type"] = "SCALAR";
      def["componentType"] = "FLOAT64";
      for (std::size_t r = 0; r < n; ++r) {
        const AttributeValue& a = cell(r);
        double v = std::numeric_limits<double>::lowest();
        if (const auto* d = std::get_if<double>(&a)) v = *d;
        else if (const auto* i = std::get_if<std::int64_t>(&a)) v = static_cast<double>(*i);
        if (!std::isfinite(v) || v == std::numeric_limits<double>::lowest()) {
          v = std::numeric_limits<double>::lowest();
          missing = true;
        }
        appendBytes<double>(bytes, v);
      }
      if (missing) def["noData"] = std::numeric_limits<double>::lowest();
    } else {
      def["type"] = "STRING";
      std::vector<std::uint8_t> offsets;
      for (std::size_t r = 0; r < n; ++r) {
        const AttributeValue& a = cell(r);
        std::string v;
        if (const auto* str = std::get_if<std::string>(&a)) v = *str;
        else if (const auto* i = std::get_if<std::int64_t>(&a)) v = std::to_string(*i);
        else if (const auto* d = std::get_if<double>(&a)) { if (std::isfinite(*d)) v = Json(*d).dump(); }
        if (v.empty()) missing = true;
        appendBytes<std::uint32_t>(offsets, static_cast<std::uint32_t>(bytes.size()));
        bytes.insert(bytes.end(), v.begin(), v.end());
      }
      appendBytes<std::uint32_t>(offsets, static_cast<std::uint32_t>(bytes.size()));
      if (missing) def["noData"] = "";
      if (bytes.empty()) {  // every value missing: the column is omitted (glTF has no empty buffer views)
        props[pid] = std::move(def);
        continue;
      }
      col["stringOffsets"] = view(std::move(offsets));
      col["stringOffsetType"] = "UINT32";
    }
    col["values"] = view(std::move(bytes));
    props[pid] = std::move(def);
    columns[pid] = std::move(col);
  }
  classes[classId] = {{"name", t.name}, {"properties", std::move(props)}};
  tables.push_back({{"name", t.name}, {"class", classId}, {"count", n}, {"properties", std::move(columns)}});
  return static_cast<int>(tables.size() - 1);
}

Json MetadataWriter::schema() {
  Json s = {{"id", "theatergen"}, {"classes", std::move(classes)}};
  if (!enums.empty()) s["enums"] = std::move(enums);
  return s;
}

LandCoverTexture MetadataWriter::addLandCover(const LandCoverRaster& raster, const ViewFn& addView) {
  LandCoverTexture out;
  // one texel class per property texture, one property per layer (channel i), each property id
  // unique in the file: CesiumJS declares every property texture's properties in one shader struct
  out.texelClass = metadataId("landcover_texel", classIds);
  Json props = Json::object();
  std::vector<std::string> names;
  for (const LandCoverLayer& layer : raster.layers) {
    const PropertyTable& t = *layer.table;
    auto it = landCoverTables_.find(&t);
    if (it == landCoverTables_.end()) {  // the enum and the property table, once per class table
      const std::string enumId = metadataId(t.name + "_class", classIds);
      Json values = Json::array();
      for (std::size_t r = 0; r < t.rows.size(); ++r) {
        const auto* name = t.rows[r].empty() ? nullptr : std::get_if<std::string>(&t.rows[r][0]);
        values.push_back({{"name", name ? *name : "class_" + std::to_string(r)}, {"value", r}});
      }
      enums[enumId] = {{"name", t.name == "landcover" ? std::string("land cover class") : t.name + " class"}, {"valueType", "UINT8"}, {"values", std::move(values)}};
      it = landCoverTables_.emplace(&t, std::make_pair(enumId, add(t, addView))).first;
    }
    const std::string pid = metadataId(t.name + "_class", textureProperties_);
    // SCALAR UINT8, not ENUM: CesiumJS cannot compile ENUM property textures into its shaders
    // (CesiumGS/cesium#11550); the enum still names the values
    props[pid] = {{"name", t.name == "landcover" ? std::string("class") : t.name + " class"},
                  {"description", "the class value of layer '" + t.name + "': row of the property table '" + t.name + "', named by the enum '" +
                                      it->second.first + "' (0: none)"},
                  {"type", "SCALAR"}, {"componentType", "UINT8"}, {"required", true}};
    out.properties.push_back(pid);
    out.propertyTables.push_back(it->second.second);
    names.push_back("'" + t.name + "'");
  }
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  classes[out.texelClass] = {{"name", "land cover texel"},
                             {"description", "the land cover classes of the ground under each texel, one property per layer; its "
                                             "properties are row <class value> of the property table of its layer (" + list + ")"},
                             {"properties", std::move(props)}};
  return out;
}

int MetadataWriter::addPropertyTexture(const LandCoverTexture& lc, int textureIndex, int texCoord) {
  Json props = Json::object();
  for (std::size_t i = 0; i < lc.properties.size(); ++i)
    props[lc.properties[i]] = {{"index", textureIndex}, {"texCoord", texCoord}, {"channels", {int(i)}}};
  propertyTextures.push_back({{"class", lc.texelClass}, {"properties", std::move(props)}});
  return static_cast<int>(propertyTextures.size() - 1);
}

bool hasLandCover(const Mesh& m) {
  if (!m.landCover || m.landCover->layers.empty() || m.landCover->layers.size() > kMaxLandCoverLayers || m.indices.empty() ||
      m.landCoverUvs.size() != 2 * m.vertexCount() || m.landCover->grid.cells() == 0)
    return false;
  return std::all_of(m.landCover->layers.begin(), m.landCover->layers.end(),
                     [&](const LandCoverLayer& l) { return l.table && l.classes.size() == m.landCover->grid.cells(); });
}

namespace {

// The texel offset of grid b's origin in grid a's texels, when the two grids share their texels
// (same dx, dy, origins a whole number of texels apart); false otherwise.
bool texelOffset(const GridGeometry& a, const GridGeometry& b, long& dc, long& dr) {
  if (a.dx != b.dx || a.dy != b.dy) return false;
  const double c = (b.x0 - a.x0) / a.dx, r = (b.y0 - a.y0) / a.dy;
  dc = std::lround(c);
  dr = std::lround(r);
  return std::fabs(c - double(dc)) < 1e-6 && std::fabs(r - double(dr)) < 1e-6;
}

// Same layers: the same class tables in the same order.
bool sameTables(const LandCoverRaster& a, const LandCoverRaster& b) {
  return a.layers.size() == b.layers.size() &&
         std::equal(a.layers.begin(), a.layers.end(), b.layers.begin(), [](const LandCoverLayer& x, const LandCoverLayer& y) { return x.table == y.table; });
}

}  // namespace

FileLandCover fileLandCover(const std::vector<Mesh>& meshes) {
  FileLandCover out;
  out.raster.resize(meshes.size());
  out.uvs.resize(meshes.size());
  // groups of meshes whose rasters share a table and texels: (first mesh, its members)
  std::vector<std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const Mesh& m = meshes[i];
    if (!hasLandCover(m)) continue;
    out.raster[i] = m.landCover;
    if (!m.uvs.empty()) out.set = 1;
    else if (out.set < 0) out.set = 0;
    long dc = 0, dr = 0;
    auto g = std::find_if(groups.begin(), groups.end(), [&](const std::vector<std::size_t>& gr) {
      const LandCoverRaster& first = *meshes[gr.front()].landCover;
      return sameTables(first, *m.landCover) && texelOffset(first.grid, m.landCover->grid, dc, dr);
    });
    if (g == groups.end()) groups.push_back({i});
    else g->push_back(i);
  }
  for (const auto& gr : groups) {
    std::set<const LandCoverRaster*> distinct;
    for (std::size_t i : gr) distinct.insert(meshes[i].landCover.get());
    if (distinct.size() < 2) continue;
    // the union of the crops, in texels of the first one's grid
    const GridGeometry& g0 = meshes[gr.front()].landCover->grid;
    long c0 = 0, r0 = 0, c1 = g0.width, r1 = g0.height;
    for (const LandCoverRaster* r : distinct) {
      long dc = 0, dr = 0;
      texelOffset(g0, r->grid, dc, dr);
      c0 = std::min(c0, dc), r0 = std::min(r0, dr);
      c1 = std::max(c1, dc + r->grid.width), r1 = std::max(r1, dr + r->grid.height);
    }
    auto merged = std::make_shared<LandCoverRaster>();
    for (const auto& l : meshes[gr.front()].landCover->layers) merged->layers.push_back({{}, l.table});
    merged->grid = g0;
    merged->grid.width = int(c1 - c0);
    merged->grid.height = int(r1 - r0);
    merged->grid.x0 = g0.x0 + double(c0) * g0.dx;
    merged->grid.y0 = g0.y0 + double(r0) * g0.dy;
    for (auto& l : merged->layers) l.classes.assign(merged->grid.cells(), 0);
    const auto W = std::size_t(merged->grid.width);
    for (const LandCoverRaster* r : distinct) {
      long dc = 0, dr = 0;
      texelOffset(merged->grid, r->grid, dc, dr);
      const auto w = std::size_t(r->grid.width);
      for (std::size_t k = 0; k < merged->layers.size(); ++k)
        for (std::size_t row = 0; row < std::size_t(r->grid.height); ++row)
          std::copy_n(r->layers[k].classes.begin() + std::ptrdiff_t(row * w), w,
                      merged->layers[k].classes.begin() + std::ptrdiff_t((std::size_t(dr) + row) * W + std::size_t(dc)));
    }
    for (std::size_t i : gr) {
      const Mesh& m = meshes[i];
      const GridGeometry& g = m.landCover->grid;
      long dc = 0, dr = 0;
      texelOffset(merged->grid, g, dc, dr);
      std::vector<float>& uv = out.uvs[i];
      uv.resize(m.landCoverUvs.size());
      for (std::size_t v = 0; v + 1 < uv.size(); v += 2) {
        uv[v] = float((double(m.landCoverUvs[v]) * g.width + double(dc)) / merged->grid.width);
        uv[v + 1] = float((double(m.landCoverUvs[v + 1]) * g.height + double(dr)) / merged->grid.height);
      }
      out.raster[i] = merged;
    }
  }
  return out;
}

std::vector<std::uint8_t> landCoverPng(const LandCoverRaster& raster) {
  Image img;
  img.grid = raster.grid;
  const std::size_t n = raster.layers.size(), cells = raster.grid.cells();
  if (n == 1) {
    img.channels = 1;
    img.pixels = raster.layers[0].classes;
    return encodePng(img);
  }
  // RGB, layer i in channel i, unused channels 0: not grey + alpha (a browser decodes it to
  // L, L, L, A, so channel 1 would not be the second layer) nor RGBA (alpha may be premultiplied)
  img.channels = 3;
  img.pixels.assign(3 * cells, 0);
  for (std::size_t k = 0; k < n && k < 3; ++k)
    for (std::size_t c = 0; c < cells; ++c) img.pixels[3 * c + k] = raster.layers[k].classes[c];
  return encodePng(img);
}

}  // namespace tg::gltfmeta
