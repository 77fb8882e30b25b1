#pragma once
// Helpers of the `theatergen serve` tests: the synthetic terrain, an in-process server on a free
// port, raw HTTP requests (for what httplib's client would not send), base64, the process RSS.
#include <httplib.h>

#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "data/raster.hpp"
#include "query/terrain_query.hpp"
#include "serve/server.hpp"

namespace tg::test {

// A server over `surface` on 127.0.0.1, a free port, serving `files` (may be empty), running on
// its own thread until destroyed.
struct RunningServer {
  RunningServer(const query::TerrainSurface& surface, const std::filesystem::path& files, serve::ServeOptions options = {});
  ~RunningServer();
  std::unique_ptr<serve::Server> server;
  std::thread thread;
  int port = 0;
  [[nodiscard]] httplib::Client client() const;
};

// Sends `request` as it is on a new connection and returns the whole response (until the server
// closes: send "Connection: close").
std::string rawRequest(int port, const std::string& request);

std::string base64Decode(const std::string& in);

// The memory this process holds, kB: VmRSS; under AddressSanitizer the heap bytes still
// allocated (freed blocks stay in ASan's quarantine, up to 256 MiB, and keep VmRSS growing).
long memoryKb();
// What memoryKb measures ("VmRSS" or "live heap (ASan)").
const char* memoryMeasure();

}  // namespace tg::test
