// Buildings and roads as obstacles and surfaces (query/features.hpp). Issue 13; the paper's §1.3
// (inter-visibility checks, the features' metadata). Ray casting: Embree 3 (rtcIntersect1 over a
// robust BVH of the model's triangles); the first hit is then put back on its triangle's plane in
// double precision. The footprint index is a uniform bucket grid of the triangles' boxes.
#include "query/features.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "core/diagnostics.hpp"
#include "core/parallel.hpp"

namespace tg::query {

namespace {
constexpr double kEarthRadius = 6371000.0;
constexpr double kEnd = 1e-6;     // metres of a line's ends that never block
constexpr double kChord = 100.0;  // metres: the longest chord of a curved line
using V3 = std::array<double, 3>;

V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 cross(const V3& a, const V3& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

[[noreturn]] void embreeError(RTCDevice device, const std::string& what) {
  throw Error("Embree failed to " + what + " (error " + std::to_string(int(rtcGetDeviceError(device))) + ")",
              "a model with fewer triangles, or check the Embree installation (libembree-dev)");
}

// The chords of a line: n pieces, the curve's z(t) = za + dz t + curve t^2 at their ends.
struct Curve {
  V3 a;
  double dx, dy, dz, curve;
  int pieces;
  [[nodiscard]] V3 at(double t) const { return {a[0] + dx * t, a[1] + dy * t, a[2] + dz * t + curve * t * t}; }
};

Curve curveOf(const V3& a, const V3& b, const SightOptions& o) {
  Curve c{a, b[0] - a[0], b[1] - a[1], 0, 0, 1};
  const double l2 = std::hypot(c.dx, c.dy);
  c.curve = o.curvature ? (1.0 - o.refraction) * l2 * l2 / (2 * kEarthRadius) : 0.0;
  c.dz = (b[2] - a[2]) - c.curve;
  if (c.curve > 0) c.pieces = std::max(1, int(std::ceil(l2 / kChord)));
  return c;
}

// Moller-Trumbore in double, edges included: t of o + t d on the triangle, or nullopt.
std::optional<double> intersect(const V3& o, const V3& d, const V3& p0, const V3& p1, const V3& p2) {
  const V3 e1 = sub(p1, p0), e2 = sub(p2, p0), pv = cross(d, e2);
  const double det = dot(e1, pv);
  if (det == 0) return std::nullopt;
  const double inv = 1.0 / det;
  const V3 tv = sub(o, p0);
  const double u = dot(tv, pv) * inv;
  if (u < 0 || u > 1) return std::nullopt;
  const V3 qv = cross(tv, e1);
  const double v = dot(d, qv) * inv;
  if (v < 0 || u + v > 1) return std::nullopt;
  return dot(e2, qv) * inv;
}

// Whether the 2D triangle (a, b, c) meets the box [x0, x1] x [y0, y1] (separating axes).
bool triangleMeetsBox(const V3& a, const V3& b, const V3& c, double x0, double y0, double x1, double y1) {
  if (std::max({a[0], b[0], c[0]}) < x0 || std::min({a[0], b[0], c[0]}) > x1) return false;
  if (std::max({a[1], b[1], c[1]}) < y0 || std::min({a[1], b[1], c[1]}) > y1) return false;
  const V3* p[3] = {&a, &b, &c};
  for (int e = 0; e < 3; ++e) {
    const V3& s = *p[e];
    const V3& t = *p[(e + 1) % 3];
    const V3& other = *p[(e + 2) % 3];
    const double nx = -(t[1] - s[1]), ny = t[0] - s[0];
    const double side = nx * (other[0] - s[0]) + ny * (other[1] - s[1]);
    // the box lies wholly on the side of this edge away from the triangle: separated
    double best = -std::numeric_limits<double>::infinity();
    for (double bx : {x0, x1})
      for (double by : {y0, y1}) best = std::max(best, (side > 0 ? 1 : -1) * (nx * (bx - s[0]) + ny * (by - s[1])));
    if (best < 0) return false;
  }
  return true;
}
}  // namespace

const char* kindName(FeatureKind k) { return k == FeatureKind::Building ? "building" : "road"; }

struct FeatureScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<std::vector<V3>> corners;  // per mesh, per vertex: local metres in double
  // Footprint buckets (local metres): the non-vertical triangles whose box meets each cell.
  double bx0 = 0, by0 = 0, cell = 1;
  int bw = 0, bh = 0;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> buckets;  // (mesh, triangle)
  // Every triangle's box (brute force): mesh, triangle, x0, y0, x1, y1, z0, z1.
  struct Box {
    std::uint32_t mesh, tri;
    double x0, y0, x1, y1, z0, z1;
  };
  std::vector<Box> boxes;
  // The boxes by strips of kStrip m in y (local), for the brute force: a box is in every strip
  // it meets, so a line visits every box of the strips its y range covers.
  static constexpr double kStrip = 16.0;
  double sy0 = 0;
  std::vector<std::vector<std::uint32_t>> strips;
  double zTop = 0;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

FeatureScene::FeatureScene(std::shared_ptr<const Model> model, std::string id)
    : model_(std::move(model)), id_(std::move(id)), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  for (const Mesh& mesh : model_->meshes)
    if ((mesh.role == MeshRole::Buildings || mesh.role == MeshRole::Roads) && mesh.triangleCount() > 0)
      meshes_.push_back({&mesh, mesh.role == MeshRole::Buildings ? FeatureKind::Building : FeatureKind::Road});
    else if (mesh.role == MeshRole::Water && mesh.triangleCount() > 0)
      water_.push_back(&mesh);
  m.device = rtcNewDevice("threads=1");
  if (!m.device) throw Error("Embree could not start (rtcNewDevice)", "check the Embree installation (libembree-dev)");
  m.scene = rtcNewScene(m.device);
  rtcSetSceneFlags(m.scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(m.scene, RTC_BUILD_QUALITY_HIGH);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  m.zTop = -1e300;
  std::set<std::pair<std::size_t, std::uint32_t>> ids;
  for (std::size_t k = 0; k < meshes_.size(); ++k) {
    const Mesh& mesh = *meshes_[k].mesh;
    const std::size_t nv = mesh.vertexCount(), nt = mesh.triangleCount();
    RTCGeometry g = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
    auto* ix = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), nt));
    if (!v || !ix) embreeError(m.device, "allocate the buffers of mesh '" + mesh.name + "'");
    std::copy(mesh.positions.begin(), mesh.positions.begin() + std::ptrdiff_t(3 * nv), v);
    std::copy(mesh.indices.begin(), mesh.indices.begin() + std::ptrdiff_t(3 * nt), ix);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(m.scene, g, unsigned(k));
    rtcReleaseGeometry(g);
    std::vector<V3> c(nv);
    for (std::size_t i = 0; i < nv; ++i) {
      c[i] = {mesh.positions[3 * i], mesh.positions[3 * i + 1], mesh.positions[3 * i + 2]};
      x0 = std::min(x0, c[i][0]), x1 = std::max(x1, c[i][0]), y0 = std::min(y0, c[i][1]), y1 = std::max(y1, c[i][1]);
      m.zTop = std::max(m.zTop, c[i][2]);
    }
    for (std::uint32_t t = 0; t < nt; ++t) {
      const V3 &a = c[mesh.indices[3 * t]], &b = c[mesh.indices[3 * t + 1]], &d = c[mesh.indices[3 * t + 2]];
      m.boxes.push_back({std::uint32_t(k), t, std::min({a[0], b[0], d[0]}), std::min({a[1], b[1], d[1]}), std::max({a[0], b[0], d[0]}),
                         std::max({a[1], b[1], d[1]}), std::min({a[2], b[2], d[2]}), std::max({a[2], b[2], d[2]})});
      ids.insert({k, featureOf(k, t)});
    }
    triangles_ += nt;
    m.corners.push_back(std::move(c));
  }
  features_ = ids.size();
  rtcCommitScene(m.scene);
  if (rtcGetDeviceError(m.device) != RTC_ERROR_NONE) embreeError(m.device, "build its scene");
  if (m.boxes.empty()) return;
  m.sy0 = y0;
  m.strips.resize(std::size_t((y1 - y0) / Impl::kStrip) + 1);
  for (std::size_t i = 0; i < m.boxes.size(); ++i)
    for (std::size_t k = std::size_t((m.boxes[i].y0 - y0) / Impl::kStrip); k <= std::size_t((m.boxes[i].y1 - y0) / Impl::kStrip); ++k)
      m.strips[k].push_back(std::uint32_t(i));
  // buckets of about 8 triangles each on average, at least 1 m, at most 1024 x 1024
  const double area = std::max(1.0, (x1 - x0) * (y1 - y0));
  m.cell = std::max({1.0, std::sqrt(area * 8 / double(m.boxes.size())), std::max(x1 - x0, y1 - y0) / 1024});
  m.bx0 = x0;
  m.by0 = y0;
  m.bw = int((x1 - x0) / m.cell) + 1;
  m.bh = int((y1 - y0) / m.cell) + 1;
  m.buckets.resize(std::size_t(m.bw) * std::size_t(m.bh));
  for (const auto& b : m.boxes) {
    const auto& c = m.corners[b.mesh];
    const auto* ix = &meshes_[b.mesh].mesh->indices[3 * b.tri];
    const V3 &p0 = c[ix[0]], &p1 = c[ix[1]], &p2 = c[ix[2]];
    if ((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]) == 0) continue;  // vertical: no footprint
    for (int r = int((b.y0 - y0) / m.cell); r <= int((b.y1 - y0) / m.cell); ++r)
      for (int q = int((b.x0 - x0) / m.cell); q <= int((b.x1 - x0) / m.cell); ++q)
        m.buckets[std::size_t(r) * std::size_t(m.bw) + std::size_t(q)].push_back({b.mesh, b.tri});
  }
}

FeatureScene::~FeatureScene() = default;

std::uint32_t FeatureScene::featureOf(std::size_t mesh, std::uint32_t t) const {
  const Mesh& m = *meshes_[mesh].mesh;
  const std::uint32_t v = m.indices[3 * std::size_t(t)];
  return v < m.featureIds.size() ? m.featureIds[v] : 0;
}

FeatureKind FeatureScene::kind(const FeatureRef& f) const { return meshes_[f.mesh].kind; }

std::array<Point3, 3> FeatureScene::triangle(std::size_t mesh, std::uint32_t t) const {
  std::array<Point3, 3> out;
  for (int i = 0; i < 3; ++i) {
    const V3& c = impl_->corners[mesh][meshes_[mesh].mesh->indices[3 * std::size_t(t) + std::size_t(i)]];
    const auto p = frame().toMap(c[0], c[1], c[2]);
    out[std::size_t(i)] = {p[0], p[1], p[2]};
  }
  return out;
}

// The first hit of o + t d for t in [t0, t1] (local metres): Embree, then the exact t on its plane.
std::optional<FeatureHit> FeatureScene::cast(V3 o, V3 d, double t0, double t1) const {
  if (meshes_.empty()) return std::nullopt;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = float(o[0]), rh.ray.org_y = float(o[1]), rh.ray.org_z = float(o[2]);
  rh.ray.dir_x = float(d[0]), rh.ray.dir_y = float(d[1]), rh.ray.dir_z = float(d[2]);
  rh.ray.tnear = float(t0);
  rh.ray.tfar = float(t1);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  FeatureHit h;
  h.feature = {rh.hit.geomID, featureOf(rh.hit.geomID, rh.hit.primID)};
  h.triangle = rh.hit.primID;
  double t = rh.ray.tfar;
  // the exact t on the triangle's plane (Embree's is single precision)
  const auto& c = impl_->corners[rh.hit.geomID];
  const auto* ix = &meshes_[rh.hit.geomID].mesh->indices[3 * std::size_t(rh.hit.primID)];
  const V3 n = cross(sub(c[ix[1]], c[ix[0]]), sub(c[ix[2]], c[ix[0]]));
  const double nd = dot(n, d);
  if (std::fabs(nd) > 1e-9 * std::sqrt(dot(n, n) * dot(d, d))) t = std::clamp(dot(n, sub(c[ix[0]], o)) / nd, t0, t1);
  h.fraction = t;
  return h;
}

std::optional<FeatureHit> FeatureScene::castBrute(V3 o, V3 d, double t0, double t1) const {
  const double x0 = std::min(o[0] + d[0] * t0, o[0] + d[0] * t1), x1 = std::max(o[0] + d[0] * t0, o[0] + d[0] * t1);
  const double y0 = std::min(o[1] + d[1] * t0, o[1] + d[1] * t1), y1 = std::max(o[1] + d[1] * t0, o[1] + d[1] * t1);
  const double z0 = std::min(o[2] + d[2] * t0, o[2] + d[2] * t1), z1 = std::max(o[2] + d[2] * t0, o[2] + d[2] * t1);
  std::optional<FeatureHit> best;
  const Impl& m = *impl_;
  if (m.strips.empty()) return best;
  const double k0 = std::floor((y0 - m.sy0) / Impl::kStrip), k1 = std::floor((y1 - m.sy0) / Impl::kStrip);
  if (k1 < 0 || k0 >= double(m.strips.size())) return best;
  for (std::size_t k = std::size_t(std::max(0.0, k0)); k <= std::min(std::size_t(k1), m.strips.size() - 1); ++k)
  for (const std::uint32_t i : m.strips[k]) {
    const auto& b = m.boxes[i];
    if (b.x1 < x0 || b.x0 > x1 || b.y1 < y0 || b.y0 > y1 || b.z1 < z0 || b.z0 > z1) continue;
    const auto& c = impl_->corners[b.mesh];
    const auto* ix = &meshes_[b.mesh].mesh->indices[3 * std::size_t(b.tri)];
    const auto t = intersect(o, d, c[ix[0]], c[ix[1]], c[ix[2]]);
    if (!t || *t < t0 || *t > t1 || (best && *t >= best->fraction)) continue;
    best = FeatureHit{{b.mesh, featureOf(b.mesh, b.tri)}, b.tri, *t, {}};
  }
  return best;
}

namespace {
// Casts the chords of a line through `cast` (local metres): the first hit, with its fraction of
// the whole line and its map point.
template <class Cast>
std::optional<FeatureHit> castLine(const LocalFrame& frame, const Point3& from, const Point3& to, const SightOptions& o, Cast&& cast) {
  const auto a = frame.toLocal(from.x, from.y, from.z), b = frame.toLocal(to.x, to.y, to.z);
  const Curve c = curveOf({a[0], a[1], a[2]}, {b[0], b[1], b[2]}, o);
  const double len = std::sqrt(c.dx * c.dx + c.dy * c.dy + (b[2] - a[2]) * (b[2] - a[2]));
  if (len <= 2 * kEnd) return std::nullopt;
  const double e = kEnd / len;
  for (int i = 0; i < c.pieces; ++i) {
    const double s0 = double(i) / c.pieces, s1 = double(i + 1) / c.pieces;
    const V3 p = c.at(s0), q = c.at(s1);
    // the chord p + u (q - p), u in 0..1 for s in s0..s1
    const double u0 = i == 0 ? e * c.pieces : 0.0, u1 = i == c.pieces - 1 ? 1.0 - e * c.pieces : 1.0;
    if (u0 >= u1) continue;
    if (auto h = cast(p, sub(q, p), u0, u1)) {
      const double s = s0 + h->fraction * (s1 - s0);
      const V3 at = c.at(s);
      const auto m = frame.toMap(at[0], at[1], at[2] - c.curve * s * s);
      h->fraction = s;
      h->point = {m[0], m[1], m[2]};
      return h;
    }
  }
  return std::nullopt;
}
}  // namespace

std::optional<FeatureHit> FeatureScene::firstHit(const Point3& from, const Point3& to, const SightOptions& o) const {
  return castLine(frame(), from, to, o, [this](const V3& p, const V3& d, double t0, double t1) { return cast(p, d, t0, t1); });
}

std::optional<FeatureHit> FeatureScene::firstHitBruteForce(const Point3& from, const Point3& to, const SightOptions& o) const {
  return castLine(frame(), from, to, o, [this](const V3& p, const V3& d, double t0, double t1) { return castBrute(p, d, t0, t1); });
}

std::optional<FeatureHit> FeatureScene::top(double x, double y) const {
  const Impl& im = *impl_;
  if (meshes_.empty() || im.buckets.empty()) return std::nullopt;
  const auto l = frame().toLocal(x, y, 0);
  // no non-vertical triangle's box meets the point's bucket: nothing above it (the viewshed asks every cell)
  const double bq = std::floor((l[0] - im.bx0) / im.cell), br = std::floor((l[1] - im.by0) / im.cell);
  if (bq < 0 || br < 0 || bq >= im.bw || br >= im.bh || im.buckets[std::size_t(br) * std::size_t(im.bw) + std::size_t(bq)].empty()) return std::nullopt;
  const double z0 = impl_->zTop + 10;
  auto h = cast({l[0], l[1], z0}, {0, 0, -1}, 0, 1e7);
  if (!h) return std::nullopt;
  const auto m = frame().toMap(l[0], l[1], z0 - h->fraction);
  h->point = {m[0], m[1], m[2]};
  h->fraction = 0;
  return h;
}

std::vector<FeatureRef> FeatureScene::featuresIn(double x0, double y0, double x1, double y1, std::size_t cap, std::size_t& total) const {
  total = 0;
  const Impl& m = *impl_;
  if (m.buckets.empty()) return {};
  const auto a = frame().toLocal(std::min(x0, x1), std::min(y0, y1), 0), b = frame().toLocal(std::max(x0, x1), std::max(y0, y1), 0);
  const int q0 = std::max(0, int(std::floor((a[0] - m.bx0) / m.cell))), q1 = std::min(m.bw - 1, int(std::floor((b[0] - m.bx0) / m.cell)));
  const int r0 = std::max(0, int(std::floor((a[1] - m.by0) / m.cell))), r1 = std::min(m.bh - 1, int(std::floor((b[1] - m.by0) / m.cell)));
  std::set<FeatureRef> found;
  for (int r = r0; r <= r1; ++r)
    for (int q = q0; q <= q1; ++q)
      for (const auto& [mesh, t] : m.buckets[std::size_t(r) * std::size_t(m.bw) + std::size_t(q)]) {
        const FeatureRef f{mesh, featureOf(mesh, t)};
        if (found.count(f)) continue;
        const auto& c = m.corners[mesh];
        const auto* ix = &meshes_[mesh].mesh->indices[3 * std::size_t(t)];
        if (triangleMeetsBox(c[ix[0]], c[ix[1]], c[ix[2]], a[0], a[1], b[0], b[1])) found.insert(f);
      }
  total = found.size();
  std::vector<FeatureRef> out(found.begin(), found.end());
  if (out.size() > cap) out.resize(cap);
  return out;
}

namespace {
// Sets `flag` in every cell of `g` whose square, shrunk by `shrink` metres on each side, meets the
// non-vertical triangle (p0, p1, p2) of `frame`'s local metres.
void markCells(const LocalFrame& frame, const GridGeometry& g, const V3& p0, const V3& p1, const V3& p2, double shrink, std::uint8_t flag,
               std::vector<std::uint8_t>& mask) {
  if ((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]) == 0) return;
  // the cells of the triangle's box (map), each tested as its square in local metres
  const auto lo = frame.toMap(std::min({p0[0], p1[0], p2[0]}), std::min({p0[1], p1[1], p2[1]}), 0);
  const auto hi = frame.toMap(std::max({p0[0], p1[0], p2[0]}), std::max({p0[1], p1[1], p2[1]}), 0);
  const double ca = (lo[0] - g.x0) / g.dx, cb = (hi[0] - g.x0) / g.dx, ra = (lo[1] - g.y0) / g.dy, rb = (hi[1] - g.y0) / g.dy;
  const int c0 = std::max(0, int(std::floor(std::min(ca, cb)))), c1 = std::min(g.width - 1, int(std::floor(std::max(ca, cb))));
  const int r0 = std::max(0, int(std::floor(std::min(ra, rb)))), r1 = std::min(g.height - 1, int(std::floor(std::max(ra, rb))));
  for (int r = r0; r <= r1; ++r)
    for (int q = c0; q <= c1; ++q) {
      std::uint8_t& cell = mask[std::size_t(r) * std::size_t(g.width) + std::size_t(q)];
      if (cell & flag) continue;
      const auto a = frame.toLocal(g.x0 + q * g.dx, g.y0 + r * g.dy, 0), e = frame.toLocal(g.x0 + (q + 1) * g.dx, g.y0 + (r + 1) * g.dy, 0);
      if (triangleMeetsBox(p0, p1, p2, std::min(a[0], e[0]) + shrink, std::min(a[1], e[1]) + shrink, std::max(a[0], e[0]) - shrink,
                           std::max(a[1], e[1]) - shrink))
        cell |= flag;
    }
}
}  // namespace

std::vector<std::uint8_t> FeatureScene::buildingMask(const GridGeometry& g) const {
  std::vector<std::uint8_t> mask(g.cells(), 0);
  const Impl& m = *impl_;
  for (const auto& b : m.boxes) {
    if (meshes_[b.mesh].kind != FeatureKind::Building) continue;
    const auto& c = m.corners[b.mesh];
    const auto* ix = &meshes_[b.mesh].mesh->indices[3 * std::size_t(b.tri)];
    markCells(frame(), g, c[ix[0]], c[ix[1]], c[ix[2]], 0.0, 1, mask);
  }
  return mask;
}

std::vector<std::uint8_t> FeatureScene::waterMask(const GridGeometry& g) const {
  std::vector<std::uint8_t> mask(g.cells(), 0);
  constexpr double kTouch = 1e-3;  // metres: a square that only touches the water's edge or corner is dry
  for (const Mesh* w : water_) {
    const auto corner = [&](std::uint32_t v) { return V3{w->positions[3 * v], w->positions[3 * v + 1], w->positions[3 * v + 2]}; };
    for (std::size_t t = 0; t < w->triangleCount(); ++t)
      markCells(frame(), g, corner(w->indices[3 * t]), corner(w->indices[3 * t + 1]), corner(w->indices[3 * t + 2]), kTouch, 1, mask);
  }
  return mask;
}

std::vector<std::uint8_t> FeatureScene::obstacleMask(const GridGeometry& g) const {
  std::vector<std::uint8_t> mask = buildingMask(g);
  const std::vector<std::uint8_t> water = waterMask(g);
  for (std::size_t i = 0; i < mask.size(); ++i) mask[i] = std::uint8_t((mask[i] ? kBuildingCell : 0) | (water[i] ? kWaterCell : 0));
  return mask;
}

Json FeatureScene::featureJson(const FeatureRef& f) const {
  const Mesh& mesh = *meshes_[f.mesh].mesh;
  Json attrs = Json::object();
  if (mesh.table && f.id < mesh.table->rows.size()) {
    const auto& row = mesh.table->rows[f.id];
    for (std::size_t k = 0; k < mesh.table->fields.size() && k < row.size(); ++k) {
      const AttributeValue& v = row[k];
      Json jv;
      if (const auto* i = std::get_if<std::int64_t>(&v)) jv = *i;
      else if (const auto* d = std::get_if<double>(&v)) jv = *d;
      else if (const auto* s = std::get_if<std::string>(&v)) jv = *s;
      attrs[mesh.table->fields[k].name] = std::move(jv);
    }
  }
  return {{"kind", kindName(meshes_[f.mesh].kind)}, {"id", f.id}, {"mesh", mesh.name}, {"attributes", std::move(attrs)}};
}

std::optional<double> topHeight(const TerrainSurface& terrain, const FeatureScene* features, double x, double y) {
  const auto ground = terrain.height(x, y);
  const auto f = features ? features->top(x, y) : std::nullopt;
  if (f && (!ground || f->point.z >= *ground)) return f->point.z;
  return ground;
}

namespace {
Obstructed combine(const Sight& terrain, const std::optional<FeatureHit>& f, const Point3& from, const Point3& to) {
  Obstructed o{terrain, std::nullopt};
  if (f && (terrain.visible || f->fraction < terrain.fraction)) {
    o.sight.visible = false;
    o.sight.fraction = f->fraction;
    o.sight.distance = f->fraction * std::hypot(to.x - from.x, to.y - from.y);
    o.sight.obstruction = f->point;
    o.feature = f;
  }
  return o;
}
}  // namespace

Obstructed lineOfSight(const TerrainSurface& terrain, const FeatureScene* features, const Point3& from, const Point3& to, const SightOptions& o) {
  const Sight s = terrain.lineOfSight(from, to, o);
  return combine(s, features ? features->firstHit(from, to, o) : std::nullopt, from, to);
}

void lineOfSight(const TerrainSurface& terrain, const FeatureScene* features, std::span<const Point3> from, std::span<const Point3> to,
                 std::span<Obstructed> out, const SightOptions& options, int threads) {
  if (from.size() != to.size() || out.size() != from.size()) throw Error("lineOfSight: from, to and out differ in size");
  constexpr std::size_t kChunk = 1024;
  parallelFor<NoState>((from.size() + kChunk - 1) / kChunk, threads, [&](std::size_t chunk, NoState&) {
    const std::size_t end = std::min(from.size(), (chunk + 1) * kChunk);
    for (std::size_t i = chunk * kChunk; i < end; ++i) out[i] = lineOfSight(terrain, features, from[i], to[i], options);
  });
}

Obstructed lineOfSightBruteForce(const TerrainSurface& terrain, const FeatureScene* features, const Point3& from, const Point3& to,
                                 const SightOptions& o) {
  const Sight s = terrain.lineOfSightBruteForce(from, to, o);
  return combine(s, features ? features->firstHitBruteForce(from, to, o) : std::nullopt, from, to);
}

}  // namespace tg::query
