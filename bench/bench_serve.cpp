// bench_serve: single queries over HTTP to `theatergen serve` (serve/server.hpp, issue 13's
// target: p99 under 5 ms) on the synthetic region at 1 m (2 km x 2 km by default). The server
// runs in this process with its default limits (8 workers); clients are httplib clients on
// kept-alive connections to 127.0.0.1. Prints latency p50/p99 and throughput of GET /height and
// GET /los (lines of 0.8-1.2 km, 2 m above the ground) with 1 client, then with CLIENTS at once.
//   bench_serve [SIZE_M] [REQUESTS] [CLIENTS]     e.g. bench_serve 2000 20000 8
#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "serve/server.hpp"
#include "synth/region.hpp"

using namespace tg;
using Clock = std::chrono::steady_clock;

namespace {

// `count` request targets: heights at random points, or lines of 0.8-1.2 km 2 m above the ground.
std::vector<std::string> targets(const query::TerrainSurface& s, std::size_t count, bool los, unsigned seed) {
  const GridGeometry& g = s.raster().grid;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(g.cellX(0), g.cellX(g.width - 1)), uy(g.cellY(g.height - 1), g.cellY(0)), ul(800, 1200),
      ua(0, 2 * std::numbers::pi);
  std::vector<std::string> out;
  while (out.size() < count) {
    const double x = ux(rng), y = uy(rng), l = ul(rng), a = ua(rng);
    const double x2 = x + l * std::cos(a), y2 = y + l * std::sin(a);
    if (!s.height(x, y) || !s.height(x2, y2)) continue;
    char buf[160];
    if (los) std::snprintf(buf, sizeof buf, "/los?from=%.3f,%.3f,2&to=%.3f,%.3f,2&above_ground=true", x, y, x2, y2);
    else std::snprintf(buf, sizeof buf, "/height?at=%.3f,%.3f", x, y);
    out.emplace_back(buf);
  }
  return out;
}

// Sends every target from `clients` kept-alive connections; prints latency percentiles and throughput.
void measure(int port, const std::vector<std::string>& all, int clients, const char* what) {
  std::vector<std::vector<double>> lat(static_cast<std::size_t>(clients));
  std::vector<int> errors(static_cast<std::size_t>(clients), 0);
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c)
    threads.emplace_back([&, c] {
      httplib::Client cli("127.0.0.1", port);
      cli.set_keep_alive(true);
      cli.set_tcp_nodelay(true);
      for (std::size_t i = std::size_t(c); i < all.size(); i += std::size_t(clients)) {
        const auto s = Clock::now();
        const auto r = cli.Get(all[i]);
        lat[std::size_t(c)].push_back(std::chrono::duration<double, std::milli>(Clock::now() - s).count());
        if (!r || r->status != 200) ++errors[std::size_t(c)];
      }
    });
  for (auto& t : threads) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  std::vector<double> l;
  int err = 0;
  for (int c = 0; c < clients; ++c) l.insert(l.end(), lat[std::size_t(c)].begin(), lat[std::size_t(c)].end()), err += errors[std::size_t(c)];
  std::sort(l.begin(), l.end());
  const auto pct = [&](double p) { return l[std::min(l.size() - 1, std::size_t(p * double(l.size())))]; };
  std::printf("| %s | %d | %zu | %.3f | %.3f | %.3f | %.0f | %d |\n", what, clients, l.size(), pct(0.5), pct(0.99), l.back(), double(l.size()) / wall, err);
}

}  // namespace

int main(int argc, char** argv) {
  const int size = argc > 1 ? std::atoi(argv[1]) : 2000;
  const std::size_t requests = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 20000;
  const int clients = argc > 3 ? std::atoi(argv[3]) : 8;
  const query::TerrainSurface surface(regionDem({}, size, size));
  serve::ServeOptions o;
  o.port = 0;
  serve::Server server("Dem", surface, o);
  const int port = server.bind();
  std::thread run([&] { server.run(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::printf("synthetic region %d m x %d m at 1 m; server on 127.0.0.1:%d, %d workers, %u hardware threads\n\n", size, size, port, o.threads,
              std::thread::hardware_concurrency());
  std::printf("| request | clients | count | p50 (ms) | p99 (ms) | max (ms) | per second | errors |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  measure(port, targets(surface, requests / 10, false, 1), 1, "warm-up GET /height");
  for (const bool los : {false, true}) {
    const auto t = targets(surface, requests, los, los ? 3 : 2);
    measure(port, t, 1, los ? "GET /los (0.8-1.2 km)" : "GET /height");
    measure(port, t, clients, los ? "GET /los (0.8-1.2 km)" : "GET /height");
  }
  server.stop();
  run.join();
  return 0;
}
