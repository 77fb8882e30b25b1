// extractRoadsFromLidar: centrelines refined by LiDAR ground points (thesis 5.2, listings 5.1
// and 5.2), with the extensions its chapters 6.3 and 7 ask for.
//
// Thesis method, per road: scan lines across the road every scanSpacing metres; the ground
// points within band/2 of a scan line projected onto it (t of the thesis's projection formula);
// the cross-section resampled into n sections of sectionWidth (first and last half as wide),
// each the mean height of its points; lines between section centres whose absolute slope exceeds
// the average absolute slope of the cross-section split it into flat runs (listing 5.1); the
// best run by length plus (lightly weighted) elevation above the cross-section's median; the
// implausible ones filtered; the midpoints smoothed over +-3 neighbours (listing 5.2); the widths
// averaged (here over their middle half).
// Extensions (each measured in docs/roads.md, bench/roads_eval):
//   - junctions (fig. 6.9): scan lines stop 3 m short of where they cross other roads'
//     centrelines (stations within 5 m of another road, or scan lines under 8 m: not used);
//   - flat fields (fig. 6.10): a run wider than maxWidth, or without a kerb or ditch (a departure
//     of at least minEdgeDrop from the run's own cross-section line within 3 m) on both sides, or not planar across (RMS about its least-squares line above
//     maxRoughness: the RANSAC-like planarity test chapter 7 suggests), is rejected;
//   - intensity (chapter 7): when the points carry intensity and the flat run holds two clearly
//     different intensity classes, the run is narrowed to the sections of the road's class (the
//     darker one), which separates the carriageway from flat shoulders, and a run of the lighter
//     class is rejected (a lawn between two streets is as flat as a street);
//   - proximity: the candidate score loses proximityWeight per metre between the candidate's
//     middle and the input centreline (flat fields beside the road score long runs otherwise);
//   - outliers: midpoints farther than maxShift from the median of their +-5 accepted
//     neighbours, or widths far from their neighbours', are rejected before smoothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <optional>

#include "ops/feature_util.hpp"
#include "ops/registry.hpp"
#include "ops/roads.hpp"

namespace tg {

using namespace opsupport;

namespace {

using Line = std::vector<geom::Pt>;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  return v[m];
}

struct CloudPoint {
  double x, y, z, intensity;
};

// The option checks: positive spacings, a scan line wider than a section, metric features.
void checkInputs(const FeatureSet& roads, const ExtractOptions& o, const std::string& pointer, const std::string& id) {
  if (!(o.scanSpacing > 0) || !(o.sectionWidth > 0) || !(o.searchHalfWidth > o.sectionWidth) || !(o.band > 0))
    throw Error(Diagnostic{Severity::Error, {}, pointer + "/args", id,
                           "scan_spacing, section_width and band must be > 0, and search_half_width > section_width", {}});
  if (roads.crs.isGeographic())
    throw Error(Diagnostic{Severity::Error, {}, pointer, id, "the road features are in a geographic CRS (degrees)",
                           "reproject them to a metric CRS in the acquisition (\"crs\": e.g. the point cloud's)"});
}

// The ground points (classes o.classes) of the cloud, heights in metres; `hasIntensity` when one
// carries an intensity. Throws when there is none.
std::vector<CloudPoint> groundPoints(const PointCloud& cloud, const ExtractOptions& o, bool& hasIntensity,
                                     const std::string& pointer, const std::string& id) {
  const double vu = cloud.verticalUnit > 0 ? cloud.verticalUnit : 1.0;
  std::vector<CloudPoint> cps;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint8_t c = i < cloud.classification.size() ? cloud.classification[i] : 2;
    if (std::find(o.classes.begin(), o.classes.end(), static_cast<int>(c)) == o.classes.end()) continue;
    const double in = i < cloud.intensity.size() ? cloud.intensity[i] : 0.0;
    hasIntensity |= in > 0;
    cps.push_back({cloud.x[i], cloud.y[i], cloud.z[i] * vu, in});
  }
  if (cps.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer + "/args/classes", id,
                           "the point cloud has no point of the ground classes " + [&] {
                             std::string s;
                             for (int c : o.classes) s += (s.empty() ? "" : ",") + std::to_string(c);
                             return s;
                           }(),
                           "classify the ground (class 2) or set \"classes\""});
  return cps;
}

// Every line of the features in the cloud's CRS (`toCloud` when set; repeated points dropped,
// lines under 2 points left out), `featureOf` the index of each one's feature. Throws when none.
std::vector<Line> linesInCloudCrs(const FeatureSet& roads, const std::optional<Transformer>& toCloud, std::vector<std::size_t>& featureOf,
                                  const std::string& pointer, const std::string& id) {
  std::vector<Line> lines;
  for (std::size_t fi = 0; fi < roads.features.size(); ++fi) {
    const Feature& f = roads.features[fi];
    if (f.geometry.type != Geometry::Type::Line) continue;
    for (const auto& l : f.geometry.lines) {
      Line line;
      for (const Point3& p : l) {
        double x = p.x, y = p.y;
        if (toCloud) {
          const auto t = toCloud->transform(x, y);
          x = t[0];
          y = t[1];
        }
        if (line.empty() || std::hypot(x - line.back()[0], y - line.back()[1]) > 1e-3) line.push_back({x, y});
      }
      if (line.size() >= 2) {
        lines.push_back(std::move(line));
        featureOf.push_back(fi);
      }
    }
  }
  if (lines.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer, id, "the road features have no line geometry",
                           "give extractRoadsFromLidar road centrelines (lines)"});
  return lines;
}

// A scan line's cross-section: n + 1 sections of width w from `from` to hiH (metres across the
// road, left > 0), each with its point count, mean height and intensity (empty ones linear
// between the nearest filled ones), the raw (across, z) points, and which sections are in an
// unmeasured span of 1.5 m or more.
struct CrossSection {
  double from = 0, hiH = 0, loH = 0, w = 0;
  std::size_t n = 0;
  std::vector<double> z, in;
  std::vector<int> cnt;
  std::vector<std::array<double, 2>> raw;
  std::vector<bool> gap;
  double zMed = 0;         // median section height
  bool contrast = false;   // two intensity classes (intensity used)
  double sectionThr = 0;   // between them
  [[nodiscard]] double pos(std::size_t k) const { return from + static_cast<double>(k) * w; }
};

// A flat run [ka, kb] of sections checked as a road candidate: plausible (ok) or why not, its
// sections after narrowing to the darker intensity class, width, score and mid shift.
struct Checked {
  bool ok = false;
  const char* why = "no candidate";
  std::size_t ka = 0, kb = 0;
  double width = 0, score = -1e300, shift = 0;
};

// Sections: sums to means; the empty ones linear between the nearest filled ones; the unmeasured
// spans of 1.5 m or more marked as gaps (a road is not assumed where nothing was measured).
void averageSections(CrossSection& cs) {
  const std::size_t n = cs.n;
  auto& z = cs.z;
  auto& in = cs.in;
  const auto& cnt = cs.cnt;
  for (std::size_t k = 0; k <= n; ++k)
    if (cnt[k] > 0) {
      z[k] = z[k] / cnt[k];
      in[k] = in[k] / cnt[k];
    }
  // Empty sections: linear between the nearest filled ones.
  for (std::size_t k = 0; k <= n; ++k) {
    if (cnt[k] > 0) continue;
    std::size_t lo = k, hi = k;
    while (lo > 0 && cnt[lo] == 0) --lo;
    while (hi < n && cnt[hi] == 0) ++hi;
    const bool hasLo = cnt[lo] > 0, hasHi = cnt[hi] > 0;
    if (hasLo && hasHi) {
      const double t = static_cast<double>(k - lo) / static_cast<double>(hi - lo);
      z[k] = z[lo] + t * (z[hi] - z[lo]);
      in[k] = in[lo] + t * (in[hi] - in[lo]);
    } else {
      z[k] = hasLo ? z[lo] : z[hi];
      in[k] = hasLo ? in[lo] : in[hi];
    }
  }
  // Unmeasured spans of 1.5 m or more (buildings, water) break flat runs: a road is not
  // assumed where nothing was measured.
  cs.gap.assign(n + 1, false);
  for (std::size_t k = 0; k <= n;) {
    if (cnt[k] > 0) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e < n && cnt[e + 1] == 0) ++e;
    if (static_cast<double>(e - k + 1) * cs.w >= 1.5)
      for (std::size_t j = k; j <= e; ++j) cs.gap[j] = true;
    k = e + 1;
  }
}

// Listing 5.1: the flat runs, split where the slope between section centres exceeds the average
// absolute slope, or at a gap.
std::vector<std::pair<std::size_t, std::size_t>> flatRuns(const CrossSection& cs) {
  const std::size_t n = cs.n;
  const auto& z = cs.z;
  const double w = cs.w;
  double avg = 0;
  for (std::size_t k = 0; k < n; ++k) avg += std::fabs(z[k + 1] - z[k]) / w;
  avg /= static_cast<double>(n);
  std::vector<std::pair<std::size_t, std::size_t>> cand;
  std::size_t start = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (std::fabs(z[k + 1] - z[k]) / w > avg || cs.gap[k] || cs.gap[k + 1]) {
      if (start != k) cand.emplace_back(start, k);
      start = k + 1;
    }
  if (start != n) cand.emplace_back(start, n);
  return cand;
}

// Intensity: a run [ka, kb] holding two distinct intensity classes is narrowed to its longest
// dark run (which may go on beyond it), when that is at least minWidth; fracL / fracR are then the
// dark shares of the mixed sections next to it.
void narrowToDark(const CrossSection& cs, double minWidth, std::size_t& ka, std::size_t& kb, double& fracL, double& fracR) {
  const std::size_t n = cs.n;
  const auto& in = cs.in;
  const std::size_t ca0 = ka, cb0 = kb;
  double imin = 1e300, imax = -1e300;
  for (std::size_t k = ka; k <= kb; ++k) {
    imin = std::min(imin, in[k]);
    imax = std::max(imax, in[k]);
  }
  if (!(imax - imin > 0.15 * imax)) return;
  const double thr = (imin + imax) / 2;
  std::size_t bestA = 0, bestB = 0;
  double bestLen = -1;
  for (std::size_t k = ka; k <= kb;) {
    if (in[k] >= thr) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e + 1 <= kb && in[e + 1] < thr) ++e;
    const double len = cs.pos(e) - cs.pos(k);
    if (len > bestLen) {
      bestLen = len;
      bestA = k;
      bestB = e;
    }
    k = e + 1;
  }
  // The dark run may go on beyond the flat run (noise breaks flat runs inside roads).
  if (bestLen >= 0) {
    while (bestA > 0 && in[bestA - 1] < thr) --bestA;
    while (bestB < n && in[bestB + 1] < thr) ++bestB;
    bestLen = cs.pos(bestB) - cs.pos(bestA);
  }
  if (bestLen >= minWidth) {
    ka = bestA;
    kb = bestB;
    // Sub-section edges: a mixed section next to the dark run adds the dark share of
    // its intensity (linear between the dark and light means).
    double dark = 0, light = 0;
    std::size_t nd = 0, nl = 0;
    for (std::size_t k = ca0; k <= cb0; ++k) {
      if (k >= ka && k <= kb) { dark += in[k]; ++nd; }
      else if (in[k] >= thr) { light += in[k]; ++nl; }
    }
    if (nd > 0 && nl > 0) {
      dark /= static_cast<double>(nd);
      light /= static_cast<double>(nl);
      if (light > dark) {
        if (ka > 0) fracL = std::clamp((light - in[ka - 1]) / (light - dark), 0.0, 1.0);
        if (kb < n) fracR = std::clamp((light - in[kb + 1]) / (light - dark), 0.0, 1.0);
      }
    }
  }
}

// Whether the run [ka, kb] has a kerb or a ditch: a departure of at least minEdgeDrop from the
// run's own cross-section line (least squares over its sections) within 3 m beyond one edge
// (edgeSides 1) or both.
bool hasEdges(const CrossSection& cs, const ExtractOptions& o, std::size_t ka, std::size_t kb) {
  const std::size_t n = cs.n;
  const auto& z = cs.z;
  double sx = 0, sz = 0, sxx = 0, sxz = 0;
  for (std::size_t k = ka; k <= kb; ++k) {
    sx += cs.pos(k); sz += z[k]; sxx += cs.pos(k) * cs.pos(k); sxz += cs.pos(k) * z[k];
  }
  const auto m = static_cast<double>(kb - ka + 1);
  const double den = m * sxx - sx * sx;
  const double fa = den != 0 ? (m * sxz - sx * sz) / den : 0.0, fb = (sz - fa * sx) / m;
  double dropL = 0, dropR = 0;
  const auto reachK = static_cast<std::size_t>(std::ceil(3.0 / cs.w));
  for (std::size_t k = ka > reachK ? ka - reachK : 0; k < ka; ++k) dropL = std::max(dropL, std::fabs(z[k] - fa * cs.pos(k) - fb));
  for (std::size_t k = kb + 1; k <= std::min(n, kb + reachK); ++k) dropR = std::max(dropR, std::fabs(z[k] - fa * cs.pos(k) - fb));
  return o.edgeSides >= 2 ? std::min(dropL, dropR) >= o.minEdgeDrop : std::max(dropL, dropR) >= o.minEdgeDrop;
}

// Whether the raw points over the run [ka, kb] are planar across: RMS about their least-squares
// line at most maxRoughness (fewer than 3 points: not judged).
bool planarAcross(const CrossSection& cs, double maxRoughness, std::size_t ka, std::size_t kb) {
  double sx = 0, sz = 0, sxx = 0, sxz = 0;
  std::size_t m = 0;
  const double lo = cs.pos(ka) - cs.w / 2, hi = cs.pos(kb) + cs.w / 2;
  for (const auto& [x, zz] : cs.raw)
    if (x >= lo && x <= hi) {
      sx += x; sz += zz; sxx += x * x; sxz += x * zz;
      ++m;
    }
  if (m < 3) return true;
  const double den = static_cast<double>(m) * sxx - sx * sx;
  const double slope = den != 0 ? (static_cast<double>(m) * sxz - sx * sz) / den : 0.0;
  const double icpt = (sz - slope * sx) / static_cast<double>(m);
  double ss = 0;
  for (const auto& [x, zz] : cs.raw)
    if (x >= lo && x <= hi) ss += (zz - icpt - slope * x) * (zz - icpt - slope * x);
  return !(std::sqrt(ss / static_cast<double>(m)) > maxRoughness);
}

// The flat run [ka, kb] as a road candidate: score (length, elevation above the median, distance
// to the centreline), narrowed to the darker class, then rejected when of the lighter class, too
// narrow or wide, without kerb or ditch, or rough.
Checked checkRun(const CrossSection& cs, const ExtractOptions& o, bool useIntensity, std::size_t ka, std::size_t kb) {
  Checked r;
  double fracL = 0, fracR = 0;
  double zm = 0;
  for (std::size_t k = ka; k <= kb; ++k) zm += cs.z[k];
  zm /= static_cast<double>(kb - ka + 1);
  r.score = cs.pos(kb) - cs.pos(ka) + o.elevationWeight * (zm - cs.zMed) - o.proximityWeight * std::fabs((cs.pos(ka) + cs.pos(kb)) / 2);
  // Intensity: narrow to the darker class when the run holds two distinct ones.
  if (useIntensity && kb > ka + 2) narrowToDark(cs, o.minWidth, ka, kb, fracL, fracR);
  r.ka = ka;
  r.kb = kb;
  if (cs.contrast) {  // the road is the darker class where the cross-section has two
    double im = 0;
    for (std::size_t k = ka; k <= kb; ++k) im += cs.in[k];
    if (im / static_cast<double>(kb - ka + 1) >= cs.sectionThr) {
      r.why = "intensity";
      return r;
    }
  }
  r.width = cs.pos(kb) - cs.pos(ka) + cs.w + (fracL + fracR) * cs.w;  // section centres to outer section edges
  r.shift = (fracR - fracL) * cs.w / 2;
  if (r.width < o.minWidth) {
    r.why = "too narrow";
    return r;
  }
  if (r.width > o.maxWidth) {
    r.why = "too wide";
    return r;
  }
  // Departure from the run's own cross-section line within 3 m beyond each edge: a kerb or a
  // ditch, not the slope of a hillside.
  if (o.minEdgeDrop > 0 && !hasEdges(cs, o, ka, kb)) {
    r.why = "flat field";
    return r;
  }
  if (o.maxRoughness > 0 && !planarAcross(cs, o.maxRoughness, ka, kb)) {
    r.why = "rough";
    return r;
  }
  r.ok = true;
  return r;
}

// Outliers: accepted scan lines whose mid offset is farther than maxShift from the median of
// their +-5 accepted neighbours', or whose width is far from theirs, are rejected ("outlier").
// Returns the scan lines still accepted.
std::vector<std::size_t> rejectOutliers(std::vector<ScanLine>& scans, const std::vector<double>& offsets, const ExtractOptions& o) {
  std::vector<std::size_t> acc;
  for (std::size_t i = 0; i < scans.size(); ++i)
    if (scans[i].accepted) acc.push_back(i);
  std::vector<bool> bad(acc.size(), false);
  for (std::size_t a = 0; a < acc.size(); ++a) {
    std::vector<double> offs, ws;
    for (std::size_t b = a >= 5 ? a - 5 : 0; b < std::min(acc.size(), a + 6); ++b)
      if (b != a) {
        offs.push_back(offsets[acc[b]]);
        ws.push_back(scans[acc[b]].width);
      }
    if (offs.size() < 2) continue;
    const double mo = median(offs), mw = median(ws);
    if (std::fabs(offsets[acc[a]] - mo) > o.maxShift || std::fabs(scans[acc[a]].width - mw) > std::max(1.0, 0.25 * mw)) bad[a] = true;
  }
  std::vector<std::size_t> kept;
  for (std::size_t a = 0; a < acc.size(); ++a) {
    if (bad[a]) {
      scans[acc[a]].accepted = false;
      scans[acc[a]].rejected = "outlier";
    } else {
      kept.push_back(acc[a]);
    }
  }
  return kept;
}

// The refined centreline of `road` from its `kept` scan lines (stations `st`, left vectors
// `lefts`, mid offsets `offsets`), back in the features' CRS (`fromCloud`), and its width.
void refineCentreline(ExtractedRoad& road, const std::vector<std::size_t>& kept, const Line& st, const std::vector<geom::Pt>& lefts,
                      const std::vector<double>& offsets, const std::optional<Transformer>& fromCloud) {
  // Listing 5.2: +-3 moving average of the midpoints; the ends keep the road's full length
  // (the end stations moved by the nearest accepted offset).
  Line mids;
  for (std::size_t i : kept) mids.push_back(road.scans[i].mid);
  Line smoothed;
  for (std::size_t i = 0; i < mids.size(); ++i) {
    const std::size_t lo = i >= 3 ? i - 3 : 0, hi = std::min(i + 3, mids.size() - 1);
    geom::Pt sum{0, 0};
    for (std::size_t j = lo; j <= hi; ++j) {
      sum[0] += mids[j][0];
      sum[1] += mids[j][1];
    }
    const auto cnt = static_cast<double>(hi - lo + 1);
    smoothed.push_back({sum[0] / cnt, sum[1] / cnt});
  }
  Line result;
  const std::size_t first = kept.front(), last = kept.back();
  if (first > 0) result.push_back({st.front()[0] + lefts.front()[0] * offsets[first], st.front()[1] + lefts.front()[1] * offsets[first]});
  result.insert(result.end(), smoothed.begin(), smoothed.end());
  if (last + 1 < st.size()) result.push_back({st.back()[0] + lefts.back()[0] * offsets[last], st.back()[1] + lefts.back()[1] * offsets[last]});
  if (fromCloud)
    for (auto& p : result) {
      const auto t = fromCloud->transform(p[0], p[1]);
      p = {t[0], t[1]};
    }
  // Widths averaged as in the thesis, over the middle half (a trimmed mean: the few wrong
  // candidates the filters let through do not pull it).
  std::vector<double> ws;
  for (std::size_t i : kept) ws.push_back(road.scans[i].width);
  std::sort(ws.begin(), ws.end());
  const std::size_t q = ws.size() / 4;
  double sum = 0;
  for (std::size_t i = q; i < ws.size() - q; ++i) sum += ws[i];
  road.width = sum / static_cast<double>(ws.size() - 2 * q);
  road.centreline = std::move(result);
  road.refined = true;
}

// The scan lines of every road line over the ground points (in the cloud's CRS).
class RoadScanner {
 public:
  RoadScanner(const ExtractOptions& o, const std::vector<CloudPoint>& cps, const PointIndex& index, bool useIntensity,
              const std::vector<Line>& lines, const std::vector<std::size_t>& featureOf)
      : o_(o), cps_(cps), index_(index), useIntensity_(useIntensity), lines_(lines), featureOf_(featureOf) {}

  // Line li: scan lines every scanSpacing metres, outliers rejected, and the refined centreline
  // (in the features' CRS through `fromCloud`) when enough are accepted.
  [[nodiscard]] ExtractedRoad road(std::size_t li, const std::optional<Transformer>& fromCloud) const {
    ExtractedRoad road;
    road.feature = featureOf_[li];
    const Line st = resampleLine(lines_[li], o_.scanSpacing);
    std::vector<double> offsets;  // per scan: lateral offset of the mid (left > 0)
    std::vector<geom::Pt> lefts;
    for (std::size_t si = 0; si < st.size(); ++si) {
      double offset = 0;
      geom::Pt left{};
      road.scans.push_back(scan(li, st, si, offset, left));
      offsets.push_back(offset);
      lefts.push_back(left);
    }
    const std::vector<std::size_t> kept = rejectOutliers(road.scans, offsets, o_);
    const double share = road.scans.empty() ? 0.0 : static_cast<double>(kept.size()) / static_cast<double>(road.scans.size());
    if (share >= o_.minAccepted && kept.size() >= 2) refineCentreline(road, kept, st, lefts, offsets, fromCloud);
    return road;
  }

 private:
  // The scan line at station si of line li's stations `st`: accepted with its mid `offset` (left
  // > 0) and width, or rejected with the reason; `left` is the unit vector to the left.
  ScanLine scan(std::size_t li, const Line& st, std::size_t si, double& offset, geom::Pt& left) const {
    ScanLine sc;
    sc.station = st[si];
    const geom::Pt& a = st[si > 0 ? si - 1 : si];
    const geom::Pt& b = st[si + 1 < st.size() ? si + 1 : si];
    double de = b[0] - a[0], dn = b[1] - a[1];
    const double L = std::hypot(de, dn);
    de /= L;
    dn /= L;
    const double le = -dn, ln = de;
    left = {le, ln};
    double hiH = o_.searchHalfWidth, loH = o_.searchHalfWidth;  // reach to the left / right
    if (o_.skipJunctions && !clearOfJunctions(li, sc.station, le, ln, hiH, loH)) {
      sc.rejected = "junction";
      return sc;
    }
    CrossSection cs = project(sc.station, de, dn, le, ln, hiH, loH);
    if (!enoughPoints(cs)) {
      sc.rejected = "few points";
      return sc;
    }
    averageSections(cs);
    const auto cand = flatRuns(cs);
    if (cand.empty()) {
      sc.rejected = "no candidate";
      return sc;
    }
    cs.zMed = median(cs.z);
    if (useIntensity_) {
      const auto [lo, hi] = std::minmax_element(cs.in.begin(), cs.in.end());
      cs.contrast = *hi - *lo > 0.15 * *hi;
      cs.sectionThr = (*lo + *hi) / 2;
    }
    // Every candidate is checked (the thesis checks only the best one, so a flat field beside
    // the road wins by length and the scan line is lost); the best plausible one is kept.
    Checked best, bestAny;
    for (const auto& [ca, cb] : cand) {
      const Checked r = checkRun(cs, o_, useIntensity_, ca, cb);
      if (r.score > bestAny.score) bestAny = r;
      if (r.ok && r.score > best.score) best = r;
    }
    if (!best.ok) {
      sc.rejected = bestAny.why;
      return sc;
    }
    const double mid = (cs.pos(best.ka) + cs.pos(best.kb)) / 2 + best.shift;
    offset = mid;
    sc.accepted = true;
    sc.width = best.width;
    sc.mid = {sc.station[0] + le * mid, sc.station[1] + ln * mid};
    return sc;
  }

  // Junctions (fig. 6.9): on each side the scan line stops 3 m short of where it crosses
  // another road's centreline (that road's surface would merge into the cross-section), which
  // shortens the reaches hiH (left) and loH (right). False when the station is within 5 m of
  // another road, or the scan line shorter than 8 m: not used.
  bool clearOfJunctions(std::size_t li, const geom::Pt& station, double le, double ln, double& hiH, double& loH) const {
    bool atJunction = false;
    for (std::size_t lj = 0; lj < lines_.size() && !atJunction; ++lj) {
      if (lj == li || featureOf_[lj] == featureOf_[li]) continue;
      const Line& other = lines_[lj];
      if (distanceToLine(other, station[0], station[1]) < 5.0) {
        atJunction = true;
        break;
      }
      for (std::size_t k = 0; k + 1 < other.size(); ++k) {
        // Intersection of station + t * left with the segment other[k] -> other[k+1].
        const double ex = other[k + 1][0] - other[k][0], ey = other[k + 1][1] - other[k][1];
        const double den = le * ey - ln * ex;
        if (std::fabs(den) < 1e-12) continue;
        const double qx = other[k][0] - station[0], qy = other[k][1] - station[1];
        const double t = (qx * ey - qy * ex) / den;       // along the scan line
        const double u = (qx * ln - qy * le) / den;       // along the other segment
        if (u < 0 || u > 1 || std::fabs(t) > o_.searchHalfWidth) continue;
        if (t > 0) hiH = std::min(hiH, t - 3.0);
        else loH = std::min(loH, -t - 3.0);
      }
    }
    return !(atJunction || hiH + loH < 8.0 || hiH < 2.0 || loH < 2.0);
  }

  // The points within band/2 of the scan line at `station` (direction (de, dn), left (le, ln)),
  // from loH right to hiH left, summed into the sections (z, in hold sums until averageSections).
  [[nodiscard]] CrossSection project(const geom::Pt& station, double de, double dn, double le, double ln, double hiH, double loH) const {
    CrossSection cs;
    cs.from = -loH;
    cs.hiH = hiH;
    cs.loH = loH;
    const double span = hiH + loH;
    cs.n = static_cast<std::size_t>(std::max(2L, std::lround(span / o_.sectionWidth)));
    cs.w = span / static_cast<double>(cs.n);
    cs.z.assign(cs.n + 1, 0.0);
    cs.in.assign(cs.n + 1, 0.0);
    cs.cnt.assign(cs.n + 1, 0);
    const double ext = std::max(hiH, loH) + o_.band;
    index_.forEachIn(station[0] - ext, station[1] - ext, station[0] + ext, station[1] + ext, [&](const std::array<double, 3>& q) {
      const double ax = q[0] - station[0], ay = q[1] - station[1];
      const double along = ax * de + ay * dn, across = ax * le + ay * ln;
      if (std::fabs(along) > o_.band / 2 || across < cs.from || across > hiH) return;
      const CloudPoint& cp = cps_[static_cast<std::size_t>(q[2])];
      const auto k = static_cast<std::size_t>(std::clamp(std::lround((across - cs.from) / cs.w), 0L, static_cast<long>(cs.n)));
      cs.z[k] += cp.z;
      cs.in[k] += cp.intensity;
      ++cs.cnt[k];
      cs.raw.push_back({across, cp.z});
    });
    return cs;
  }

  // Enough points near the centreline: at least half the sections within 8 m filled (beyond,
  // buildings and water may leave the cross-section empty).
  [[nodiscard]] static bool enoughPoints(const CrossSection& cs) {
    std::size_t filled = 0, central = 0;
    for (std::size_t k = 0; k <= cs.n; ++k) {
      const double x = -cs.loH + static_cast<double>(k) * (cs.hiH + cs.loH) / static_cast<double>(cs.n);
      if (std::fabs(x) > 8.0) continue;
      ++central;
      filled += cs.cnt[k] > 0;
    }
    return !(filled * 2 < central);
  }

  const ExtractOptions& o_;
  const std::vector<CloudPoint>& cps_;
  const PointIndex& index_;
  const bool useIntensity_;
  const std::vector<Line>& lines_;
  const std::vector<std::size_t>& featureOf_;
};

}  // namespace

std::vector<ExtractedRoad> extractRoads(const FeatureSet& roads, const PointCloud& cloud, const ExtractOptions& o,
                                        Diagnostics& diags, const std::string& pointer, const std::string& id) {
  checkInputs(roads, o, pointer, id);
  std::optional<Transformer> toCloud, fromCloud;
  if (!roads.crs.empty() && !cloud.crs.empty() && !roads.crs.equivalentTo(cloud.crs)) {
    toCloud.emplace(roads.crs, cloud.crs);
    fromCloud.emplace(cloud.crs, roads.crs);
  } else if (cloud.crs.empty() != roads.crs.empty()) {
    diags.warning(pointer, id, "the point cloud or the roads have no CRS: both are taken to be in the same coordinates",
                  "declare \"crs\" on the sources");
  }
  // Ground points, in a bucket index (of indices into cps: x, y, index).
  bool hasIntensity = false;
  const std::vector<CloudPoint> cps = groundPoints(cloud, o, hasIntensity, pointer, id);
  std::vector<std::array<double, 3>> pts;
  pts.reserve(cps.size());
  for (std::size_t i = 0; i < cps.size(); ++i) pts.push_back({cps[i].x, cps[i].y, static_cast<double>(i)});
  PointIndex index;
  index.build(std::move(pts), 4.0);

  // All lines in the cloud's CRS, each scanned and refined.
  std::vector<std::size_t> featureOf;
  const std::vector<Line> lines = linesInCloudCrs(roads, toCloud, featureOf, pointer, id);
  const RoadScanner scanner(o, cps, index, hasIntensity && o.useIntensity, lines, featureOf);
  std::vector<ExtractedRoad> out;
  for (std::size_t li = 0; li < lines.size(); ++li) out.push_back(scanner.road(li, fromCloud));
  std::size_t refined = 0;
  for (const auto& r : out) refined += r.refined;
  if (refined < out.size())
    diags.warning(pointer, id, std::to_string(out.size() - refined) + " of " + std::to_string(out.size()) +
                                   " road lines have too few accepted scan lines and are left as they were",
                  "check that the point cloud covers the roads and has ground classified");
  return out;
}

FeatureSet refinedFeatures(const FeatureSet& roads, const std::vector<ExtractedRoad>& extracted) {
  FeatureSet fs;
  fs.layer = roads.layer;
  fs.crs = roads.crs;
  fs.fields = roads.fields;
  int widthField = roads.fieldIndex("width");
  if (widthField < 0) {
    fs.fields.push_back({Field::Type::Real, "width"});
    widthField = static_cast<int>(fs.fields.size()) - 1;
  } else {
    fs.fields[static_cast<std::size_t>(widthField)].type = Field::Type::Real;
  }
  fs.fields.push_back({Field::Type::Real, "tg_scan_accepted"});
  fs.fields.push_back({Field::Type::Integer, "tg_refined"});
  for (std::size_t fi = 0; fi < roads.features.size(); ++fi) {
    const Feature& src = roads.features[fi];
    Feature f = src;
    f.attributes.resize(roads.fields.size());
    std::vector<const ExtractedRoad*> parts;
    for (const auto& e : extracted)
      if (e.feature == fi) parts.push_back(&e);
    std::size_t scans = 0, acc = 0;
    double wsum = 0;
    std::size_t wn = 0;
    bool any = false;
    std::vector<std::vector<Point3>> lines;
    for (const auto* e : parts) {
      for (const auto& s : e->scans) {
        ++scans;
        acc += s.accepted;
      }
      if (e->refined) {
        any = true;
        wsum += e->width;
        ++wn;
        std::vector<Point3> l;
        for (const auto& p : e->centreline) l.push_back({p[0], p[1]});
        lines.push_back(std::move(l));
      }
    }
    if (any && lines.size() == src.geometry.lines.size()) f.geometry.lines = lines;
    if (static_cast<std::size_t>(widthField) == roads.fields.size()) f.attributes.emplace_back(std::monostate{});
    if (any) f.attributes[static_cast<std::size_t>(widthField)] = wsum / static_cast<double>(wn);
    f.attributes.emplace_back(scans ? static_cast<double>(acc) / static_cast<double>(scans) : 0.0);
    f.attributes.emplace_back(std::int64_t{any ? 1 : 0});
    fs.features.push_back(std::move(f));
    for (const auto& l : fs.features.back().geometry.lines)
      for (const auto& p : l) fs.extent.expand(p.x, p.y);
  }
  return fs;
}

OperationDef extractRoadsFromLidarOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "extractRoadsFromLidar";
  s.aliases = {"ExtractRoadsFromLidar", "refineRoads"};
  s.description =
      "Refines road centrelines with LiDAR ground points (thesis 5.2): scan lines across each road, cross-sections resampled, "
      "flat runs against the average slope, the best run kept, implausible ones (too narrow or wide, no kerb or ditch, not planar, "
      "at junctions, outliers) rejected, midpoints smoothed; gives the centrelines moved onto the road and a measured width "
      "attribute (width, tg_scan_accepted, tg_refined), ready for addRoadsToMesh.";
  s.reference = "thesis 5.2, 7";
  s.inputs = {DataKind::Features};
  s.output = DataKind::Features;
  s.options = {
      option("pointcloud", OptionType::DataRef, "classified LiDAR covering the roads").req().kind("pointcloud"),
      option("classes", OptionType::IntegerList, "LAS classes read as ground").def(Json::array({2, 11})).range(0, 255),
      option("scan_spacing", OptionType::Number, "distance between scan lines along a road").def(2.0).range(0.25, 100.0).unit("m"),
      option("search_half_width", OptionType::Number, "the scan line reaches this far either side of the centreline (centreline error + half width)").def(15.0).range(2.0, 100.0).unit("m"),
      option("band", OptionType::Number, "points within band/2 of a scan line are projected on it").def(1.0).range(0.1, 20.0).unit("m"),
      option("section_width", OptionType::Number, "width of the resampled cross-section sections").def(0.5).range(0.05, 5.0).unit("m"),
      option("min_width", OptionType::Number, "narrower flat runs are rejected").def(2.5).range(0.5, 50.0).unit("m"),
      option("max_width", OptionType::Number, "wider flat runs (fields) are rejected").def(14.0).range(1.0, 100.0).unit("m"),
      option("min_edge_drop", OptionType::Number, "a run needs a kerb or ditch: a departure this large from its own cross-section line within 3 m beyond an edge (0 = thesis: not checked)").def(0.08).range(0.0, 5.0).unit("m"),
      option("edge_sides", OptionType::Integer, "how many sides of a run need that kerb or ditch (1 or 2)").def(2).range(1, 2),
      option("max_roughness", OptionType::Number, "RMS of a run's points about their least-squares line (0 = not checked)").def(0.05).range(0.0, 5.0).unit("m"),
      option("elevation_weight", OptionType::Number, "candidate score = length + this x height above the cross-section median").def(2.0).range(0.0, 100.0),
      option("proximity_weight", OptionType::Number, "score penalty per metre between a candidate's middle and the centreline (0 = thesis)").def(1.0).range(0.0, 100.0),
      option("max_shift", OptionType::Number, "midpoints farther than this from the median of their neighbours are rejected").def(2.0).range(0.1, 100.0).unit("m"),
      option("use_intensity", OptionType::Bool, "where a cross-section has two intensity classes the road is the darker: runs are narrowed to it, lighter runs rejected").def(true),
      option("skip_junctions", OptionType::Bool, "scan lines stop 3 m short of other roads' centrelines; stations within 5 m of another road, or scan lines under 8 m, are not used").def(true),
      option("min_accepted", OptionType::Number, "share of accepted scan lines below which a road is left as it was").def(0.3).range(0.0, 1.0),
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto roads = ctx.input<FeatureSet>(0);
    const std::string ref = ctx.args.string("pointcloud");
    const DataValue v = ctx.get(ref);
    const auto* pc = std::get_if<std::shared_ptr<const PointCloud>>(&v);
    if (!pc || !*pc)
      throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/pointcloud", ctx.node.id,
                             "argument 'pointcloud' of extractRoadsFromLidar is '" + ref + "', a " + toString(kindOf(v)) + ", not a point cloud",
                             "give 'pointcloud' the id of an acquired LAS file"});
    ExtractOptions o;
    o.scanSpacing = ctx.args.number("scan_spacing");
    o.searchHalfWidth = ctx.args.number("search_half_width");
    o.band = ctx.args.number("band");
    o.sectionWidth = ctx.args.number("section_width");
    o.minWidth = ctx.args.number("min_width");
    o.maxWidth = ctx.args.number("max_width");
    o.minEdgeDrop = ctx.args.number("min_edge_drop");
    o.maxRoughness = ctx.args.number("max_roughness");
    o.edgeSides = static_cast<int>(ctx.args.integer("edge_sides"));
    o.elevationWeight = ctx.args.number("elevation_weight");
    o.maxShift = ctx.args.number("max_shift");
    o.proximityWeight = ctx.args.number("proximity_weight");
    o.skipJunctions = ctx.args.boolean("skip_junctions");
    o.useIntensity = ctx.args.boolean("use_intensity");
    o.minAccepted = ctx.args.number("min_accepted");
    o.classes.clear();
    for (long long c : ctx.args.integers("classes")) o.classes.push_back(static_cast<int>(c));
    if (o.minWidth >= o.maxWidth)
      throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/min_width", ctx.node.id,
                             "min_width must be less than max_width", "e.g. 2.5 and 14"});
    const auto ex = extractRoads(*roads, **pc, o, ctx.diags, ctx.node.pointer, ctx.node.id);
    return std::shared_ptr<const FeatureSet>(std::make_shared<FeatureSet>(refinedFeatures(*roads, ex)));
  };
  return def;
}

}  // namespace tg
