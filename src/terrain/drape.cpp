// Draping an image on terrain meshes by georeferencing (paper section 4.1 step "c"; replaces the
// 0..1 stretching of thesis 5.1). See drape.hpp for the behaviour.
#include "terrain/drape.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <sstream>
#include <unordered_map>

#include "core/diagnostics.hpp"
#include "data/image_ops.hpp"
#include "geo/crs.hpp"
#include "terrain/landcover.hpp"

namespace tg {

std::string resolveTextureFormat(const std::string& format, const Image& image) {
  if (format == "png" || format == "jpeg" || format == "webp") return format;
  if (format == "jpg") return "jpeg";
  return image.channels % 2 == 0 ? "png" : "jpeg";
}

std::vector<OptionSpec> textureOptionSpecs() {
  return {
      option("texture_max_size", OptionType::Integer, "longest side of an embedded texture; larger crops are downsampled by area averaging").def(8192).range(1.0, 65536.0).unit("px"),
      enumOption("texture_format", {"auto", "png", "jpeg", "webp"},
                 "texture encoding: auto = JPEG for grey/RGB photos, PNG when the image has alpha (e.g. NoData); webp = WebP "
                 "(EXT_texture_webp: smaller than JPEG at the same quality, keeps alpha; the outputs' texture_fallback says "
                 "whether a JPEG / PNG copy goes with it)").def("auto"),
      option("texture_quality", OptionType::Integer, "JPEG and WebP quality of the textures").def(90).range(1.0, 100.0),
  };
}

std::string drapeNote(const DrapeStats& s, const std::string& image, const std::string& target) {
  std::ostringstream o;
  o << "'" << image << "' draped on '" << target << "'";
  for (const auto& c : s.crops)
    o << " (" << c.mesh << ": crop " << c.width << "x" << c.height << " px at " << c.col0 << "," << c.row0 << " -> texture "
      << c.textureWidth << "x" << c.textureHeight << ")";
  if (s.untexturedTriangles > 0) {
    const double pct = 100.0 * s.untexturedArea / std::max(1e-30, s.texturedArea + s.untexturedArea);
    o << ", " << std::lround(pct) << "% of the terrain is outside the image";
  }
  o << ". ";
  return o.str();
}

void drapeWarnings(const DrapeStats& s, const std::string& image, const std::string& pointer, const std::string& id, Diagnostics& diags) {
  if (s.crsAssumed)
    diags.warning(pointer, id, "'" + image + "' or the terrain has no CRS: their coordinates are taken to be in the same system",
                  "declare \"crs\" on both sources");
  if (s.untexturedTriangles > 0) {
    const double pct = 100.0 * s.untexturedArea / std::max(1e-30, s.texturedArea + s.untexturedArea);
    std::ostringstream m;
    m.precision(3);
    m << pct << "% of the terrain (horizontal area) lies outside image '" << image
      << "' and is left untextured (a separate mesh named <terrain>_untextured)";
    diags.warning(pointer, id, m.str(), "acquire the image over the whole terrain bbox to texture all of it");
  }
}

Error drapeError(const Error& e, const std::string& what, const std::string& pointer, const std::string& id) {
  Diagnostics out;
  for (Diagnostic d : e.diagnostics().items()) {
    d.message = what + ": " + d.message;
    if (d.pointer.empty()) d.pointer = pointer;
    if (d.id.empty()) d.id = id;
    out.add(d);
  }
  return Error(out);
}

namespace {

// A polygon vertex during clipping: pixel position, local position, normal, feature id and,
// for vertices of the original mesh, their index.
struct PV {
  double c = 0, r = 0;                 // pixel coordinates in the source image (edges at integers)
  std::array<double, 3> p{};           // east, north, up
  std::array<double, 3> n{};
  std::uint32_t fid = 0;
  long long orig = -1;
};

bool lessPV(const PV& a, const PV& b) {
  if (a.c != b.c) return a.c < b.c;
  if (a.r != b.r) return a.r < b.r;
  if (a.p[0] != b.p[0]) return a.p[0] < b.p[0];
  return a.p[1] < b.p[1];
}

// Signed distance of a vertex to clip plane k (>= 0 inside the image): c >= 0, c <= W, r >= 0, r <= H.
double dist(const PV& v, int k, double w, double h) {
  switch (k) {
    case 0: return v.c;
    case 1: return w - v.c;
    case 2: return v.r;
    default: return h - v.r;
  }
}

// The point where edge (a, b) crosses plane k. The endpoints are taken in a canonical order so
// that the two triangles sharing the edge compute bit-identical vertices.
PV crossing(const PV& a0, const PV& b0, int k, double w, double h) {
  const bool swap = lessPV(b0, a0);
  const PV& a = swap ? b0 : a0;
  const PV& b = swap ? a0 : b0;
  const double da = dist(a, k, w, h), db = dist(b, k, w, h);
  const double t = da / (da - db);
  PV v;
  v.c = a.c + t * (b.c - a.c);
  v.r = a.r + t * (b.r - a.r);
  for (int i = 0; i < 3; ++i) {
    v.p[static_cast<std::size_t>(i)] = a.p[static_cast<std::size_t>(i)] + t * (b.p[static_cast<std::size_t>(i)] - a.p[static_cast<std::size_t>(i)]);
    v.n[static_cast<std::size_t>(i)] = a.n[static_cast<std::size_t>(i)] + t * (b.n[static_cast<std::size_t>(i)] - a.n[static_cast<std::size_t>(i)]);
  }
  // Exactly on the border (no drift past it).
  if (k == 0) v.c = 0;
  else if (k == 1) v.c = w;
  else if (k == 2) v.r = 0;
  else v.r = h;
  v.fid = t < 0.5 ? a.fid : b.fid;
  return v;
}

// Sutherland-Hodgman against one plane; keeps the inside (sign +1) or the outside (sign -1).
// Vertices on the plane go to both sides.
std::vector<PV> clip(const std::vector<PV>& poly, int k, double sign, double w, double h) {
  std::vector<PV> out;
  const std::size_t n = poly.size();
  for (std::size_t i = 0; i < n; ++i) {
    const PV& a = poly[i];
    const PV& b = poly[(i + 1) % n];
    const double da = sign * dist(a, k, w, h), db = sign * dist(b, k, w, h);
    if (da >= 0) out.push_back(a);
    if ((da > 0 && db < 0) || (da < 0 && db > 0)) out.push_back(crossing(a, b, k, w, h));
  }
  return out;
}

double area2(const std::array<double, 3>& a, const std::array<double, 3>& b, const std::array<double, 3>& c) {
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

constexpr std::uint32_t kNone = 0xffffffffu;

// One output part (textured or not) of a mesh being split.
struct Part {
  Mesh mesh;
  std::vector<double> pc, pr;                       // pixel coordinates per vertex
  std::vector<std::uint32_t> fromOrig;              // original vertex -> index here (kNone)
  std::unordered_map<std::string, std::uint32_t> derived;  // bit key -> index
  double area = 0;
  bool normals = false, fids = false;

  std::uint32_t add(const PV& v) {
    if (v.orig >= 0) {
      std::uint32_t& slot = fromOrig[static_cast<std::size_t>(v.orig)];
      if (slot == kNone) slot = push(v);
      return slot;
    }
    const float key[3] = {static_cast<float>(v.p[0]), static_cast<float>(v.p[1]), static_cast<float>(v.p[2])};
    std::string k(reinterpret_cast<const char*>(key), sizeof key);
    auto it = derived.find(k);
    if (it != derived.end()) return it->second;
    const std::uint32_t i = push(v);
    derived.emplace(std::move(k), i);
    return i;
  }
  std::uint32_t push(const PV& v) {
    const auto i = static_cast<std::uint32_t>(mesh.positions.size() / 3);
    for (double x : v.p) mesh.positions.push_back(static_cast<float>(x));
    if (normals) {
      const double len = std::sqrt(v.n[0] * v.n[0] + v.n[1] * v.n[1] + v.n[2] * v.n[2]);
      for (double x : v.n) mesh.normals.push_back(static_cast<float>(len > 0 ? x / len : x));
    }
    if (fids) mesh.featureIds.push_back(v.fid);
    pc.push_back(v.c);
    pr.push_back(v.r);
    return i;
  }
  // Fan-triangulates a convex polygon, dropping degenerate pieces.
  void polygon(const std::vector<PV>& poly) {
    if (poly.size() < 3) return;
    for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
      const double a = area2(poly[0].p, poly[i].p, poly[i + 1].p);
      if (!(std::fabs(a) > 1e-12)) continue;
      const std::uint32_t i0 = add(poly[0]), i1 = add(poly[i]), i2 = add(poly[i + 1]);
      if (i0 == i1 || i1 == i2 || i0 == i2) continue;
      mesh.indices.insert(mesh.indices.end(), {i0, i1, i2});
      area += 0.5 * std::fabs(a);
    }
  }
};

}  // namespace

namespace {

std::shared_ptr<Model> drapeOnTerrain(const Model& model, const Image& image, const DrapeOptions& options, DrapeStats* statsOut) {
  DrapeStats stats;
  if (!image.georeferenced)
    throw Error("the image is not georeferenced, so it cannot be placed on the terrain",
                "use a GeoTIFF, or a PNG/JPEG with a world file, and declare its \"crs\"");
  const int W = image.grid.width, H = image.grid.height;
  if (W <= 0 || H <= 0 || image.channels < 1 || image.channels > 4 ||
      image.pixels.size() != static_cast<std::size_t>(W) * static_cast<std::size_t>(H) * static_cast<std::size_t>(image.channels))
    throw Error("the image is empty or malformed (" + std::to_string(W) + " x " + std::to_string(H) + " pixels, " +
                std::to_string(image.channels) + " channels)");
  const LocalFrame& f = model.frame;
  std::unique_ptr<Transformer> tr;
  if (f.crs.empty() || image.crs.empty()) stats.crsAssumed = true;
  else if (!f.crs.equivalentTo(image.crs)) tr = std::make_unique<Transformer>(f.crs, image.crs);

  auto out = std::make_shared<Model>(model);
  out->meshes.clear();
  Extent terrainInImage;
  for (const Mesh& mesh : model.meshes) {
    if (mesh.role != MeshRole::Terrain) {
      out->meshes.push_back(mesh);
      continue;
    }
    ++stats.terrainMeshes;
    const std::size_t nv = mesh.vertexCount();
    std::vector<double> xs(nv), ys(nv);
    for (std::size_t v = 0; v < nv; ++v) {
      const auto m = f.toMap(mesh.positions[3 * v], mesh.positions[3 * v + 1], 0.0);
      xs[v] = m[0];
      ys[v] = m[1];
    }
    if (tr && !tr->isIdentity()) tr->transform(xs.data(), ys.data(), nullptr, nv);
    // xs, ys become pixel coordinates (16 bytes per vertex; polygon vertices are made on the fly).
    for (std::size_t v = 0; v < nv; ++v) {
      if (std::isfinite(xs[v]) && std::isfinite(ys[v])) terrainInImage.expand(xs[v], ys[v]);
      xs[v] = (xs[v] - image.grid.x0) / image.grid.dx;
      ys[v] = (ys[v] - image.grid.y0) / image.grid.dy;
    }
    const bool hasNormals = mesh.normals.size() == mesh.positions.size() && !mesh.normals.empty();
    const bool hasFids = mesh.featureIds.size() == nv && nv > 0;
    auto vertex = [&](std::uint32_t v, PV& p) {
      p.c = xs[v];
      p.r = ys[v];
      for (std::size_t i = 0; i < 3; ++i) {
        p.p[i] = mesh.positions[3 * std::size_t{v} + i];
        p.n[i] = hasNormals ? mesh.normals[3 * std::size_t{v} + i] : 0.0;
      }
      p.fid = hasFids ? mesh.featureIds[v] : 0;
      p.orig = static_cast<long long>(v);
    };

    Part in, outside;
    for (Part* part : {&in, &outside}) {
      part->fromOrig.assign(nv, kNone);
      part->normals = hasNormals;
      part->fids = hasFids;
      part->mesh.role = MeshRole::Terrain;
      part->mesh.table = mesh.table;
    }
    in.mesh.name = mesh.name;
    in.mesh.positions.reserve(mesh.positions.size());  // usually all of it is on the image
    in.mesh.indices.reserve(mesh.indices.size());
    if (hasNormals) in.mesh.normals.reserve(mesh.normals.size());
    in.pc.reserve(nv);
    in.pr.reserve(nv);
    outside.mesh.name = (mesh.name.empty() ? std::string("terrain") : mesh.name) + "_untextured";
    const double w = W, h = H;
    std::vector<PV> tri(3);
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      for (std::size_t k = 0; k < 3; ++k) vertex(mesh.indices[t + k], tri[k]);
      bool finite = true;
      for (const PV& p : tri) finite = finite && std::isfinite(p.c) && std::isfinite(p.r);
      if (!finite) {  // the transformation failed: leave it untextured
        outside.polygon(tri);
        continue;
      }
      bool allIn = true, allOutOne = false;
      for (int k = 0; k < 4; ++k) {
        int inside = 0, beyond = 0;
        for (const PV& p : tri) {
          const double d = dist(p, k, w, h);
          inside += d >= 0;
          beyond += d <= 0;
        }
        allIn = allIn && inside == 3;
        allOutOne = allOutOne || beyond == 3;
      }
      if (allIn) {
        in.polygon(tri);
        continue;
      }
      if (allOutOne) {
        outside.polygon(tri);
        continue;
      }
      std::vector<PV> poly = tri;
      for (int k = 0; k < 4 && poly.size() >= 3; ++k) {
        outside.polygon(clip(poly, k, -1.0, w, h));
        poly = clip(poly, k, 1.0, w, h);
      }
      in.polygon(poly);
    }
    stats.texturedTriangles += in.mesh.triangleCount();
    stats.untexturedTriangles += outside.mesh.triangleCount();
    stats.texturedArea += in.area;
    stats.untexturedArea += outside.area;
    if (in.mesh.triangleCount() == 0) {  // nothing of this mesh is on the image
      out->meshes.push_back(mesh);
      continue;
    }

    // Crop to the textured footprint plus one pixel, clamped to the image.
    double cmin = w, cmax = 0, rmin = h, rmax = 0;
    for (std::size_t v = 0; v < in.pc.size(); ++v) {
      cmin = std::min(cmin, in.pc[v]);
      cmax = std::max(cmax, in.pc[v]);
      rmin = std::min(rmin, in.pr[v]);
      rmax = std::max(rmax, in.pr[v]);
    }
    const int c0 = std::clamp(static_cast<int>(std::floor(cmin)) - 1, 0, W - 1);
    const int c1 = std::clamp(static_cast<int>(std::ceil(cmax)) + 1, c0 + 1, W);
    const int r0 = std::clamp(static_cast<int>(std::floor(rmin)) - 1, 0, H - 1);
    const int r1 = std::clamp(static_cast<int>(std::ceil(rmax)) + 1, r0 + 1, H);
    const int cw = c1 - c0, chh = r1 - r0;
    in.mesh.uvs.resize(2 * in.pc.size());
    for (std::size_t v = 0; v < in.pc.size(); ++v) {
      in.mesh.uvs[2 * v] = static_cast<float>((in.pc[v] - c0) / cw);
      in.mesh.uvs[2 * v + 1] = static_cast<float>((in.pr[v] - r0) / chh);
    }
    Image tex = cropImage(image, c0, r0, cw, chh);
    if (options.maxSize > 0 && std::max(cw, chh) > options.maxSize) tex = downsampleToFit(tex, options.maxSize);
    tex.encoding = resolveTextureFormat(options.format, tex);
    tex.encodingQuality = options.quality;
    stats.crops.push_back({in.mesh.name, c0, r0, cw, chh, tex.grid.width, tex.grid.height});
    in.mesh.texture = std::make_shared<const Image>(std::move(tex));
    out->meshes.push_back(std::move(in.mesh));
    if (outside.mesh.triangleCount() > 0) out->meshes.push_back(std::move(outside.mesh));
  }
  if (stats.terrainMeshes == 0)
    throw Error("the model has no terrain mesh to drape the image on",
                "give a model made by HeightMapToMesh (or derived from one)");
  if (stats.texturedTriangles == 0) {
    const Extent ie = image.grid.extent();
    throw Error("the image does not cover the terrain: image extent " + ie.str() + ", terrain extent " + terrainInImage.str() +
                    " (both in the image's CRS" + (image.crs.empty() ? std::string() : " " + image.crs.name()) + ")",
                "acquire the image over the terrain's bbox, and check both CRSs");
  }
  if (statsOut) *statsOut = std::move(stats);
  return out;
}

}  // namespace

std::shared_ptr<Model> drapeImage(const Model& model, const Image& image, const DrapeOptions& options, DrapeStats* statsOut) {
  std::shared_ptr<Model> out = drapeOnTerrain(model, image, options, statsOut);
  // land cover (addLandCover before the image): re-draped on the terrain parts' new vertices
  if (model.landCover)
    for (Mesh& m : out->meshes)
      if (m.role == MeshRole::Terrain && !m.indices.empty()) drapeLandCover(m, model.landCover);
  return out;
}

}  // namespace tg
