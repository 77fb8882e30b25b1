// EXT_structural_metadata for the glTF writer (see gltf_metadata.hpp).
#include "export/gltf_metadata.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <optional>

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

namespace {

// One column of a property table: its class property definition and its buffers.
struct Column {
  Json def;
  std::vector<std::uint8_t> values, offsets;  // offsets: strings only
  const char* offsetType = "UINT32";
};

using CellFn = std::function<const AttributeValue&(std::size_t)>;

std::optional<double> numberOf(const AttributeValue& a) {
  if (const auto* d = std::get_if<double>(&a)) {
    if (std::isfinite(*d) && *d != std::numeric_limits<double>::lowest()) return *d;
  } else if (const auto* i = std::get_if<std::int64_t>(&a)) {
    return static_cast<double>(*i);
  }
  return std::nullopt;
}

std::string textOf(const AttributeValue& a) {
  if (const auto* str = std::get_if<std::string>(&a)) return *str;
  if (const auto* i = std::get_if<std::int64_t>(&a)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&a); d && std::isfinite(*d)) return Json(*d).dump();
  return {};
}

// Integers as T (its lowest value the noData of a missing one).
template <class T>
void integers(Column& c, std::size_t n, const CellFn& cell, const char* type) {
  bool missing = false;
  for (std::size_t r = 0; r < n; ++r) {
    const auto* v = std::get_if<std::int64_t>(&cell(r));
    missing |= v == nullptr;
    appendBytes<T>(c.values, v ? static_cast<T>(*v) : std::numeric_limits<T>::lowest());
  }
  c.def["type"] = "SCALAR";
  c.def["componentType"] = type;
  if (missing) c.def["noData"] = std::numeric_limits<T>::lowest();
}

// The narrowest signed type above the lowest value (the noData) holding [lo, hi].
void narrowIntegers(Column& c, std::size_t n, const CellFn& cell, std::int64_t lo, std::int64_t hi) {
  auto fits = [&](auto t) { return lo > std::numeric_limits<decltype(t)>::lowest() && hi <= std::numeric_limits<decltype(t)>::max(); };
  if (fits(std::int8_t{})) integers<std::int8_t>(c, n, cell, "INT8");
  else if (fits(std::int16_t{})) integers<std::int16_t>(c, n, cell, "INT16");
  else if (fits(std::int32_t{})) integers<std::int32_t>(c, n, cell, "INT32");
  else integers<std::int64_t>(c, n, cell, "INT64");
}

template <class T>
void reals(Column& c, std::size_t n, const CellFn& cell, const char* type) {
  bool missing = false;
  for (std::size_t r = 0; r < n; ++r) {
    const auto v = numberOf(cell(r));
    missing |= !v;
    appendBytes<T>(c.values, v ? static_cast<T>(*v) : std::numeric_limits<T>::lowest());
  }
  c.def["type"] = "SCALAR";
  c.def["componentType"] = type;
  if (missing) c.def["noData"] = std::numeric_limits<T>::lowest();
}

// Strings, offsets of `O` (missing: "", the noData).
template <class O>
void strings(Column& c, std::size_t n, const CellFn& cell, const char* offsetType) {
  bool missing = false;
  for (std::size_t r = 0; r < n; ++r) {
    const std::string v = textOf(cell(r));
    missing |= v.empty();
    appendBytes<O>(c.offsets, static_cast<O>(c.values.size()));
    c.values.insert(c.values.end(), v.begin(), v.end());
  }
  appendBytes<O>(c.offsets, static_cast<O>(c.values.size()));
  c.def["type"] = "STRING";
  c.offsetType = offsetType;
  if (missing) c.def["noData"] = "";
}

// The compact form of a column (MetadataWriter::add): integers (and reals that are all whole)
// in the narrowest integer type, other reals FLOAT32 when each is a float exactly, strings with
// few distinct values as an enum (UINT8 or UINT16 values, "(none)" for a missing one) when that
// is smaller, its values in the schema counted, other strings with UINT16 offsets when they fit. `enumOf(values, withNone)` declares the enum and
// returns its id.
Column compactColumn(const Field& field, std::size_t n, const CellFn& cell,
                     const std::function<std::string(const std::vector<std::string>&, const std::string&)>& enumOf) {
  Column c;
  if (field.type == Field::Type::Integer) {
    std::int64_t lo = 0, hi = 0;
    for (std::size_t r = 0; r < n; ++r)
      if (const auto* v = std::get_if<std::int64_t>(&cell(r))) {
        lo = std::min(lo, *v);
        hi = std::max(hi, *v);
      }
    narrowIntegers(c, n, cell, lo, hi);
    return c;
  }
  if (field.type == Field::Type::Real) {
    bool whole = true, exactFloat = true;
    std::int64_t lo = 0, hi = 0;
    for (std::size_t r = 0; r < n; ++r) {
      const auto v = numberOf(cell(r));
      if (!v) continue;
      whole = whole && std::trunc(*v) == *v && std::fabs(*v) < 9.0e15;
      exactFloat = exactFloat && static_cast<double>(static_cast<float>(*v)) == *v && static_cast<float>(*v) != std::numeric_limits<float>::lowest();
      if (whole) {
        lo = std::min(lo, static_cast<std::int64_t>(*v));
        hi = std::max(hi, static_cast<std::int64_t>(*v));
      }
    }
    if (whole) {
      // reals that are whole numbers read as integers
      std::vector<AttributeValue> asInt(n);
      for (std::size_t r = 0; r < n; ++r)
        if (const auto v = numberOf(cell(r))) asInt[r] = static_cast<std::int64_t>(*v);
      narrowIntegers(c, n, [&asInt](std::size_t r) -> const AttributeValue& { return asInt[r]; }, lo, hi);
    } else if (exactFloat) {
      reals<float>(c, n, cell, "FLOAT32");
    } else {
      reals<double>(c, n, cell, "FLOAT64");
    }
    return c;
  }
  std::map<std::string, std::uint32_t> distinct;
  bool missing = false;
  std::size_t chars = 0;
  for (std::size_t r = 0; r < n; ++r) {
    const std::string v = textOf(cell(r));
    missing |= v.empty();
    chars += v.size();
    if (!v.empty() && distinct.size() <= 65535) distinct.emplace(v, 0);
  }
  const std::size_t symbols = distinct.size() + (missing ? 1 : 0), width = symbols <= 256 ? 1 : 2;
  const std::size_t stringBytes = chars + (n + 1) * (chars <= 65535 ? 2 : 4);
  std::size_t enumBytes = width * n;
  for (const auto& d : distinct) enumBytes += d.first.size() + 26;  // its value in the schema: {"name":"…","value":k},
  if (symbols > 0 && symbols <= 65536 && enumBytes < stringBytes) {
    std::vector<std::string> names;
    for (auto& [name, value] : distinct) {
      value = static_cast<std::uint32_t>(names.size());
      names.push_back(name);
    }
    std::string none = "(none)";
    while (distinct.count(none)) none = "(" + none + ")";
    const std::string id = enumOf(names, missing ? none : std::string());
    for (std::size_t r = 0; r < n; ++r) {
      const std::string v = textOf(cell(r));
      const std::uint32_t k = v.empty() ? static_cast<std::uint32_t>(names.size()) : distinct.at(v);
      if (width == 1) appendBytes<std::uint8_t>(c.values, static_cast<std::uint8_t>(k));
      else appendBytes<std::uint16_t>(c.values, static_cast<std::uint16_t>(k));
    }
    c.def["type"] = "ENUM";
    c.def["enumType"] = id;
    if (missing) c.def["noData"] = none;
    return c;
  }
  if (chars <= 65535) strings<std::uint16_t>(c, n, cell, "UINT16");
  else strings<std::uint32_t>(c, n, cell, "UINT32");
  return c;
}

// The plain form: INT32 or INT64, FLOAT64, strings with UINT32 offsets.
Column plainColumn(const Field& field, std::size_t n, const CellFn& cell) {
  Column c;
  if (field.type == Field::Type::Integer) {
    bool fits32 = true;
    for (std::size_t r = 0; r < n; ++r)
      if (const auto* v = std::get_if<std::int64_t>(&cell(r)))
        fits32 = fits32 && *v > std::numeric_limits<std::int32_t>::min() && *v <= std::numeric_limits<std::int32_t>::max();
    if (fits32) integers<std::int32_t>(c, n, cell, "INT32");
    else integers<std::int64_t>(c, n, cell, "INT64");
  } else if (field.type == Field::Type::Real) {
    reals<double>(c, n, cell, "FLOAT64");
  } else {
    strings<std::uint32_t>(c, n, cell, "UINT32");
  }
  return c;
}

}  // namespace

int MetadataWriter::add(const PropertyTable& t, const ViewFn& addView, bool compact) {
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
    const CellFn cell = [&t, fi](std::size_t r) -> const AttributeValue& {
      static const AttributeValue none;
      return fi < t.rows[r].size() ? t.rows[r][fi] : none;
    };
    auto enumOf = [&](const std::vector<std::string>& names, const std::string& none) {
      const std::string id = metadataId(classId + "_" + pid, classIds);
      Json values = Json::array();
      for (std::size_t k = 0; k < names.size(); ++k) values.push_back({{"name", names[k]}, {"value", k}});
      if (!none.empty()) values.push_back({{"name", none}, {"value", names.size()}});
      enums[id] = {{"name", field.name}, {"valueType", values.size() <= 256 ? "UINT8" : "UINT16"}, {"values", std::move(values)}};
      return id;
    };
    Column c = compact ? compactColumn(field, n, cell, enumOf) : plainColumn(field, n, cell);
    Json def = {{"name", field.name}};
    def.update(c.def);
    Json col = Json::object();
    if (c.values.empty()) {  // every value missing (strings): the column is omitted (glTF has no empty buffer views)
      props[pid] = std::move(def);
      continue;
    }
    if (def["type"] == "STRING") {
      col["stringOffsets"] = view(std::move(c.offsets));
      col["stringOffsetType"] = c.offsetType;
    }
    col["values"] = view(std::move(c.values));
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
