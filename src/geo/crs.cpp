#include "geo/crs.hpp"

#include <proj.h>
#include <proj_experimental.h>  // proj_crs_create_bound_crs_to_WGS84

#include <cmath>
#include <limits>
#include <mutex>
#include <sstream>

#include "core/diagnostics.hpp"

namespace tg {

namespace {
// PROJ's messages are captured (not printed to stderr) and reported in our errors.
thread_local std::string lastProjMessage;
void captureLog(void*, int level, const char* msg) {
  if (level <= PJ_LOG_ERROR && msg) lastProjMessage = msg;
}

// One PROJ context per thread: PROJ objects must not be shared across threads.
PJ_CONTEXT* ctx() {
  thread_local struct Holder {
    PJ_CONTEXT* c = [] {
      PJ_CONTEXT* p = proj_context_create();
      proj_log_func(p, nullptr, captureLog);
      return p;
    }();
    ~Holder() { proj_context_destroy(c); }
  } h;
  return h.c;
}

struct PjDeleter {
  void operator()(PJ* p) const { if (p) proj_destroy(p); }
};
using PjPtr = std::unique_ptr<PJ, PjDeleter>;

std::string lastError() {
  if (!lastProjMessage.empty()) return lastProjMessage;
  const int e = proj_context_errno(ctx());
  return e ? proj_context_errno_string(ctx(), e) : "unknown PROJ error";
}
}  // namespace

struct Crs::Impl {
  std::string definition;
  std::string wkt;  // WKT2:2019, recreated per thread from this string
  std::string name;
  std::optional<std::string> epsg;
  PJ_TYPE type = PJ_TYPE_UNKNOWN;
  double unitToMetre = 1.0;
  std::string unitName;
  std::string compoundWkt;   // the whole compound CRS (horizontal + vertical), empty when not compound
  std::string verticalName;  // its vertical part's name
};

std::optional<Crs> Crs::tryFromUser(const std::string& definition, std::string* why) {
  if (definition.empty()) {
    if (why) *why = "empty CRS definition";
    return std::nullopt;
  }
  lastProjMessage.clear();
  PjPtr pj(proj_create(ctx(), definition.c_str()));
  if (!pj) {
    if (why) *why = lastError();
    return std::nullopt;
  }
  PJ_TYPE type = proj_get_type(pj.get());
  if (type == PJ_TYPE_BOUND_CRS) {
    PjPtr base(proj_get_source_crs(ctx(), pj.get()));
    if (base) { pj = std::move(base); type = proj_get_type(pj.get()); }
  }
  std::string compoundWkt, verticalName;
  if (type == PJ_TYPE_COMPOUND_CRS) {
    // Keep the horizontal part for planimetry; the vertical part only places heights on the globe.
    const char* wktOpts[] = {"MULTILINE=NO", nullptr};
    if (const char* w = proj_as_wkt(ctx(), pj.get(), PJ_WKT2_2019, wktOpts)) compoundWkt = w;
    PjPtr vert(proj_crs_get_sub_crs(ctx(), pj.get(), 1));
    if (vert && proj_get_name(vert.get())) verticalName = proj_get_name(vert.get());
    PjPtr horiz(proj_crs_get_sub_crs(ctx(), pj.get(), 0));
    if (horiz) { pj = std::move(horiz); type = proj_get_type(pj.get()); }
    if (type == PJ_TYPE_BOUND_CRS) {
      PjPtr base(proj_get_source_crs(ctx(), pj.get()));
      if (base) { pj = std::move(base); type = proj_get_type(pj.get()); }
    }
  }
  const bool isCrs = type == PJ_TYPE_GEOGRAPHIC_2D_CRS || type == PJ_TYPE_GEOGRAPHIC_3D_CRS ||
                     type == PJ_TYPE_PROJECTED_CRS || type == PJ_TYPE_GEOCENTRIC_CRS ||
                     type == PJ_TYPE_OTHER_CRS || type == PJ_TYPE_ENGINEERING_CRS;
  if (!isCrs) {
    if (why) *why = "'" + definition + "' is not a coordinate reference system";
    return std::nullopt;
  }
  auto impl = std::make_shared<Impl>();
  impl->definition = definition;
  impl->type = type;
  impl->compoundWkt = std::move(compoundWkt);
  impl->verticalName = std::move(verticalName);
  const char* opts[] = {"MULTILINE=NO", nullptr};
  if (const char* w = proj_as_wkt(ctx(), pj.get(), PJ_WKT2_2019, opts)) impl->wkt = w;
  if (const char* n = proj_get_name(pj.get())) impl->name = n;
  const char* auth = proj_get_id_auth_name(pj.get(), 0);
  const char* code = proj_get_id_code(pj.get(), 0);
  if (auth && code) {
    impl->epsg = std::string(auth) + ":" + code;
  } else {
    int* confidence = nullptr;
    PJ_OBJ_LIST* list = proj_identify(ctx(), pj.get(), "EPSG", nullptr, &confidence);
    if (list && proj_list_get_count(list) > 0 && confidence && confidence[0] >= 90) {
      PjPtr best(proj_list_get(ctx(), list, 0));
      if (const char* c = proj_get_id_code(best.get(), 0)) impl->epsg = std::string("EPSG:") + c;
    }
    if (list) proj_list_destroy(list);
    if (confidence) proj_int_list_destroy(confidence);
  }
  PjPtr cs(proj_crs_get_coordinate_system(ctx(), pj.get()));
  impl->unitToMetre = std::numeric_limits<double>::quiet_NaN();
  if (cs) {
    double conv = 0;
    const char* unitName = nullptr;
    if (proj_cs_get_axis_info(ctx(), cs.get(), 0, nullptr, nullptr, nullptr, &conv, &unitName, nullptr, nullptr)) {
      if (unitName) impl->unitName = unitName;
      const bool angular = type == PJ_TYPE_GEOGRAPHIC_2D_CRS || type == PJ_TYPE_GEOGRAPHIC_3D_CRS;
      if (!angular) impl->unitToMetre = conv;
    }
  }
  Crs c;
  c.impl_ = std::move(impl);
  return c;
}

Crs Crs::fromUser(const std::string& definition) {
  std::string why;
  auto c = tryFromUser(definition, &why);
  if (!c) throw Error("unknown CRS '" + definition.substr(0, 200) + "': " + why,
                      "use an authority code such as \"EPSG:2154\", a WKT string or a PROJ string");
  return *c;
}

const std::string& Crs::definition() const {
  static const std::string none;
  return impl_ ? impl_->definition : none;
}
std::string Crs::wkt() const { return impl_ ? impl_->wkt : std::string{}; }
std::string Crs::name() const { return impl_ ? impl_->name : std::string{"unknown"}; }
std::optional<std::string> Crs::epsgCode() const { return impl_ ? impl_->epsg : std::nullopt; }
bool Crs::isGeographic() const {
  return impl_ && (impl_->type == PJ_TYPE_GEOGRAPHIC_2D_CRS || impl_->type == PJ_TYPE_GEOGRAPHIC_3D_CRS);
}
bool Crs::isProjected() const { return impl_ && impl_->type == PJ_TYPE_PROJECTED_CRS; }
double Crs::linearUnitToMetre() const { return impl_ ? impl_->unitToMetre : 1.0; }
std::string Crs::linearUnitName() const { return impl_ ? impl_->unitName : std::string{}; }
std::string Crs::verticalName() const { return impl_ ? impl_->verticalName : std::string{}; }

bool Crs::hasHeights() const { return impl_ && (!impl_->compoundWkt.empty() || impl_->type == PJ_TYPE_GEOGRAPHIC_3D_CRS); }
std::string Crs::wktWithHeights() const {
  if (!impl_) return {};
  return impl_->compoundWkt.empty() ? impl_->wkt : impl_->compoundWkt;
}

std::string Crs::wktEsri() const {
  if (!impl_) return {};
  PjPtr pj(proj_create(ctx(), impl_->wkt.c_str()));
  if (!pj) return {};
  const char* opts[] = {"MULTILINE=NO", nullptr};
  const char* w = proj_as_wkt(ctx(), pj.get(), PJ_WKT1_ESRI, opts);
  return w ? std::string(w) : std::string{};
}

std::string Crs::projString() const {
  if (!impl_) return {};
  PjPtr pj(proj_create(ctx(), impl_->wkt.c_str()));
  if (!pj) return {};
  // A compound CRS: its horizontal part (OpenDRIVE heights are the file's own).
  if (proj_get_type(pj.get()) == PJ_TYPE_COMPOUND_CRS) {
    PjPtr h(proj_crs_get_sub_crs(ctx(), pj.get(), 0));
    if (h) pj = std::move(h);
  }
  // Bound to WGS 84 (+towgs84 / +nadgrids) when PROJ knows how: a bare PROJ string names only the
  // ellipsoid, and readers that go to longitude / latitude through it would drop the datum shift.
  PjPtr bound(proj_crs_create_bound_crs_to_WGS84(ctx(), pj.get(), nullptr));
  const char* opts[] = {"MULTILINE=NO", nullptr};
  const char* p = proj_as_proj_string(ctx(), bound ? bound.get() : pj.get(), PJ_PROJ_5, opts);
  if (!p && bound) p = proj_as_proj_string(ctx(), pj.get(), PJ_PROJ_5, opts);
  return p ? std::string(p) : std::string{};
}

std::optional<std::array<double, 2>> Crs::ellipsoidAxes() const {
  if (!impl_) return std::nullopt;
  PjPtr pj(proj_create(ctx(), impl_->wkt.c_str()));
  if (!pj) return std::nullopt;
  PjPtr ell(proj_get_ellipsoid(ctx(), pj.get()));
  if (!ell) return std::nullopt;
  double a = 0, b = 0, invF = 0;
  int computed = 0;
  if (!proj_ellipsoid_get_parameters(ctx(), ell.get(), &a, &b, &computed, &invF)) return std::nullopt;
  return std::array<double, 2>{a, b};
}

bool Crs::equivalentTo(const Crs& other) const {
  if (!impl_ || !other.impl_) return !impl_ && !other.impl_;
  if (impl_ == other.impl_ || impl_->wkt == other.impl_->wkt) return true;
  PjPtr a(proj_create(ctx(), impl_->wkt.c_str()));
  PjPtr b(proj_create(ctx(), other.impl_->wkt.c_str()));
  return a && b && proj_is_equivalent_to(a.get(), b.get(), PJ_COMP_EQUIVALENT_EXCEPT_AXIS_ORDER_GEOGCRS);
}

struct Transformer::Impl {
  PjPtr pj;
  // how it was made, for clone() (PROJJSON does not round-trip every operation, e.g. geoid grids)
  Crs from, to;
  bool vertical = false, best = false, heights = false;
  Extent area;
};

namespace {

// A conversion (a projection or its inverse, geographic to geocentric...), or a concatenation of
// conversions only: exact by definition, though PROJ gives no accuracy (-1) for it.
bool conversionOnly(PJ* op) {
  const PJ_TYPE type = proj_get_type(op);
  if (type == PJ_TYPE_CONVERSION) return true;
  if (type != PJ_TYPE_CONCATENATED_OPERATION) return false;
  const int n = proj_concatoperation_get_step_count(ctx(), op);
  for (int i = 0; i < n; ++i) {
    PjPtr step(proj_concatoperation_get_step(ctx(), op, i));
    if (!step || !conversionOnly(step.get())) return false;
  }
  return n > 0;
}

OperationInfo infoOf(PJ* op) {
  OperationInfo info;
  if (const char* n = proj_get_name(op)) info.name = n;
  info.accuracy = proj_coordoperation_get_accuracy(ctx(), op);
  info.ballpark = proj_coordoperation_has_ballpark_transformation(ctx(), op) != 0;
  info.conversion = !info.ballpark && conversionOnly(op);
  if (info.conversion && info.accuracy < 0) info.accuracy = 0;  // exact
  return info;
}

// The candidates of proj_create_operations from `src` to `dst` within the lon/lat box `area`
// (none when invalid), operations needing grids PROJ lacks left out: the most accurate one that
// is not ballpark (PROJ's order among equals), else the first one. Null when there is none.
PjPtr chooseOperation(PJ* src, PJ* dst, const Extent& area, PROJ_SPATIAL_CRITERION criterion) {
  PJ_OPERATION_FACTORY_CONTEXT* f = proj_create_operation_factory_context(ctx(), nullptr);
  if (!f) return nullptr;
  if (area.valid()) proj_operation_factory_context_set_area_of_interest(ctx(), f, area.xmin, area.ymin, area.xmax, area.ymax);
  proj_operation_factory_context_set_spatial_criterion(ctx(), f, criterion);
  proj_operation_factory_context_set_grid_availability_use(ctx(), f, PROJ_GRID_AVAILABILITY_DISCARD_OPERATION_IF_MISSING_GRID);
  PJ_OBJ_LIST* list = proj_create_operations(ctx(), src, dst, f);
  proj_operation_factory_context_destroy(f);
  if (!list) return nullptr;
  PjPtr best, first;
  double bestAccuracy = 0;
  for (int i = 0, n = proj_list_get_count(list); i < n; ++i) {
    PjPtr op(proj_list_get(ctx(), list, i));
    if (!op || !proj_coordoperation_is_instantiable(ctx(), op.get())) continue;
    const OperationInfo info = infoOf(op.get());
    if (info.ballpark) {
      if (!first) first = std::move(op);
      continue;
    }
    const double a = info.accuracy < 0 ? std::numeric_limits<double>::infinity() : info.accuracy;
    if (!best || a < bestAccuracy) {
      best = std::move(op);
      bestAccuracy = a;
    }
  }
  proj_list_destroy(list);
  return best ? std::move(best) : std::move(first);
}

}  // namespace

std::string OperationInfo::accuracyText() const {
  if (ballpark) return "ballpark";
  if (accuracy < 0) return "unknown";
  std::ostringstream s;
  s << accuracy << " m";
  return s.str();
}

Transformer Transformer::best(const Crs& from, const Crs& to, bool heightsFromVerticalCrs, const Extent& area) {
  if (from.empty() || to.empty()) throw Error("cannot transform coordinates: a CRS is unknown", "declare \"crs\" on the source or the acquisition");
  const bool vertical = heightsFromVerticalCrs && !from.impl()->compoundWkt.empty();
  Extent lonLat;  // the area of interest in degrees
  if (area.valid()) {
    const Crs geo = Crs::fromUser("EPSG:4326");
    lonLat = from.isGeographic() ? area : Transformer(from, geo).transformExtent(area);
  }
  PjPtr src(proj_create(ctx(), (vertical ? from.impl()->compoundWkt : from.wkt()).c_str()));
  PjPtr dst(proj_create(ctx(), to.wkt().c_str()));
  if (!src || !dst) throw Error("no transformation from " + from.name() + " to " + to.name() + ": " + lastError());
  PjPtr op = chooseOperation(src.get(), dst.get(), lonLat, PROJ_SPATIAL_CRITERION_STRICT_CONTAINMENT);
  if (!op || infoOf(op.get()).ballpark) {  // an area over the edge of every operation's: take those it touches
    PjPtr wider = chooseOperation(src.get(), dst.get(), lonLat, PROJ_SPATIAL_CRITERION_PARTIAL_INTERSECTION);
    if (wider && (!op || !infoOf(wider.get()).ballpark)) op = std::move(wider);
  }
  if (!op) throw Error("no transformation from " + from.name() + " to " + to.name() + " for the area " + area.str() + ": " + lastError());
  Transformer t;
  t.impl_ = std::make_unique<Impl>();
  t.op_ = infoOf(op.get());
  t.heightsApproximate_ = vertical && t.op_.ballpark;
  t.impl_->from = from;
  t.impl_->to = to;
  t.impl_->vertical = heightsFromVerticalCrs;
  t.impl_->best = true;
  t.impl_->area = area;
  t.impl_->pj.reset(proj_normalize_for_visualization(ctx(), op.get()));
  if (!t.impl_->pj) throw Error("cannot normalise transformation " + from.name() + " -> " + to.name() + ": " + lastError());
  return t;
}

Transformer Transformer::heights(const Crs& from, const Crs& to) {
  const auto named = [](const Crs& c) {  // with what its heights are
    if (!c.verticalName().empty()) return c.name() + " + " + c.verticalName();
    return c.impl() && c.impl()->type == PJ_TYPE_GEOGRAPHIC_3D_CRS ? c.name() + " (ellipsoidal heights)" : c.name();
  };
  if (!from.hasHeights() || !to.hasHeights())
    throw Error("cannot transform heights between " + named(from) + " and " + named(to) + ": " + (from.hasHeights() ? to.name() : from.name()) +
                    " has no vertical datum",
                "a compound CRS (e.g. EPSG:32632+5773) or a 3D geographic one (EPSG:4979)");
  const auto full = [](const Crs& c) { return c.impl()->compoundWkt.empty() ? c.wkt() : c.impl()->compoundWkt; };
  PjPtr src(proj_create(ctx(), full(from).c_str())), dst(proj_create(ctx(), full(to).c_str()));
  if (!src || !dst) throw Error("no transformation from " + named(from) + " to " + named(to) + ": " + lastError());
  PJ_OPERATION_FACTORY_CONTEXT* f = proj_create_operation_factory_context(ctx(), nullptr);
  if (!f) throw Error("no transformation from " + named(from) + " to " + named(to) + ": " + lastError());
  proj_operation_factory_context_set_grid_availability_use(ctx(), f, PROJ_GRID_AVAILABILITY_IGNORED);
  PJ_OBJ_LIST* list = proj_create_operations(ctx(), src.get(), dst.get(), f);
  proj_operation_factory_context_destroy(f);
  PjPtr op;
  std::string missing;
  for (int i = 0, n = list ? proj_list_get_count(list) : 0; i < n && !op; ++i) {
    PjPtr cand(proj_list_get(ctx(), list, i));
    if (!cand || infoOf(cand.get()).ballpark) continue;
    for (int g = 0, ng = proj_coordoperation_get_grid_used_count(ctx(), cand.get()); g < ng; ++g) {
      const char *shortName = nullptr, *fullName = nullptr, *package = nullptr, *url = nullptr;
      int direct = 0, open = 0, available = 0;
      if (proj_coordoperation_get_grid_used(ctx(), cand.get(), g, &shortName, &fullName, &package, &url, &direct, &open, &available) && !available) {
        if (missing.empty() && shortName) missing = shortName;
        cand.reset();
        break;
      }
    }
    if (cand && proj_coordoperation_is_instantiable(ctx(), cand.get())) op = std::move(cand);
  }
  if (list) proj_list_destroy(list);
  if (!op && !missing.empty())
    throw Error("the heights of " + named(from) + " to " + named(to) + " need PROJ's grid '" + missing + "', which is not installed",
                "install it in PROJ's data directory (projsync --file " + missing + ", or PROJ_NETWORK=ON), or give a CRS without heights "
                "(e.g. EPSG:4326) to keep Z as the terrain's heights");
  if (!op)
    throw Error("PROJ knows no transformation of heights from " + named(from) + " to " + named(to) + " (only a ballpark one, passing them through)",
                "give a CRS without heights (e.g. EPSG:4326) to keep Z as the terrain's heights");
  Transformer t;
  t.impl_ = std::make_unique<Impl>();
  t.op_ = infoOf(op.get());
  t.impl_->from = from;
  t.impl_->to = to;
  t.impl_->vertical = true;
  t.impl_->heights = true;
  t.impl_->pj.reset(proj_normalize_for_visualization(ctx(), op.get()));
  if (!t.impl_->pj) throw Error("cannot normalise transformation " + from.name() + " -> " + to.name() + ": " + lastError());
  return t;
}

Transformer Transformer::clone() const {
  // the same inputs give the same operation (PROJ's choice is deterministic)
  if (impl_ && impl_->heights) return heights(impl_->from, impl_->to);
  if (identity_ || !impl_->best) {
    Transformer t(impl_->from, impl_->to, impl_->vertical);
    return t;
  }
  Transformer t = best(impl_->from, impl_->to, impl_->vertical, impl_->area);
  if (t.op_.name != op_.name) throw Error("PROJ chose another operation for the same transformation: '" + t.op_.name + "', not '" + op_.name + "'");
  return t;
}

namespace {

// Transforms n points in place in `direction`; points PROJ cannot transform become NaN (false).
bool transformPoints(PJ* pj, PJ_DIRECTION direction, double* x, double* y, double* z, std::size_t n) {
  const std::size_t stride = sizeof(double);
  proj_trans_generic(pj, direction, x, stride, n, y, stride, n, z, z ? stride : 0, z ? n : 0, nullptr, 0, 0);
  bool ok = true;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]) || x[i] == HUGE_VAL) {
      x[i] = y[i] = std::numeric_limits<double>::quiet_NaN();
      ok = false;
    }
  }
  return ok;
}

}  // namespace

bool Transformer::inverse(double* x, double* y, double* z, std::size_t n) const {
  return identity_ || n == 0 || transformPoints(impl_->pj.get(), PJ_INV, x, y, z, n);
}

Transformer::Transformer(const Crs& from, const Crs& to) : Transformer(from, to, false) {}

Transformer::Transformer(const Crs& from, const Crs& to, bool heightsFromVerticalCrs) : impl_(std::make_unique<Impl>()) {
  impl_->from = from;
  impl_->to = to;
  impl_->vertical = heightsFromVerticalCrs;
  if (from.empty() || to.empty()) throw Error("cannot transform coordinates: a CRS is unknown",
                                             "declare \"crs\" on the source or the acquisition");
  const bool vertical = heightsFromVerticalCrs && !from.impl()->compoundWkt.empty();
  if (!vertical && from.equivalentTo(to)) {
    identity_ = true;
    return;
  }
  const std::string source = vertical ? from.impl()->compoundWkt : from.wkt();
  PjPtr raw(proj_create_crs_to_crs(ctx(), source.c_str(), to.wkt().c_str(), nullptr));
  if (raw && vertical) heightsApproximate_ = proj_coordoperation_has_ballpark_transformation(ctx(), raw.get()) != 0;
  if (!raw) throw Error("no transformation from " + from.name() + " to " + to.name() + ": " + lastError());
  op_ = infoOf(raw.get());
  impl_->pj.reset(proj_normalize_for_visualization(ctx(), raw.get()));
  if (!impl_->pj) throw Error("cannot normalise transformation " + from.name() + " -> " + to.name() + ": " + lastError());
}

Transformer::~Transformer() = default;
Transformer::Transformer(Transformer&&) noexcept = default;
Transformer& Transformer::operator=(Transformer&&) noexcept = default;

bool Transformer::transform(double* x, double* y, double* z, std::size_t n) const {
  return identity_ || n == 0 || transformPoints(impl_->pj.get(), PJ_FWD, x, y, z, n);
}

std::array<double, 3> Transformer::transform(double x, double y, double z) const {
  transform(&x, &y, &z, 1);
  return {x, y, z};
}

Extent Transformer::transformExtent(const Extent& e) const {
  if (identity_) return e;
  constexpr int k = 21;
  std::vector<double> xs, ys;
  for (int i = 0; i < k; ++i) {
    const double t = static_cast<double>(i) / (k - 1);
    const double x = e.xmin + t * e.width(), y = e.ymin + t * e.height();
    xs.insert(xs.end(), {x, x, e.xmin, e.xmax});
    ys.insert(ys.end(), {e.ymin, e.ymax, y, y});
  }
  transform(xs.data(), ys.data(), nullptr, xs.size());
  Extent out;
  for (std::size_t i = 0; i < xs.size(); ++i)
    if (std::isfinite(xs[i]) && std::isfinite(ys[i])) out.expand(xs[i], ys[i]);
  return out;
}

Crs utmCrsFor(double lon, double lat) {
  int zone = static_cast<int>(std::floor((lon + 180.0) / 6.0)) + 1;
  zone = std::clamp(zone, 1, 60);
  return Crs::fromUser("EPSG:" + std::to_string((lat >= 0 ? 32600 : 32700) + zone));
}

}  // namespace tg
