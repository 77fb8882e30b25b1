// Helpers of the `theatergen serve` tests (serve_helpers.hpp).
#include "serve_helpers.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstddef>
#include <fstream>

#include "synth/region.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define TG_LIVE_HEAP 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TG_LIVE_HEAP 1
#endif
#endif
#ifndef TG_LIVE_HEAP
#define TG_LIVE_HEAP 0
#endif
#if TG_LIVE_HEAP
// The ASan runtime's interface (sanitizer/allocator_interface.h, which GCC 12 does not install).
extern "C" std::size_t __sanitizer_get_current_allocated_bytes();
#endif

namespace tg::test {

RunningServer::RunningServer(const query::TerrainSurface& surface, const std::filesystem::path& files, serve::ServeOptions options) {
  options.port = 0;
  options.files = files;
  server = std::make_unique<serve::Server>("Dem", surface, options);
  port = server->bind();
  thread = std::thread([this] { server->run(); });
  httplib::Client c("127.0.0.1", port);
  for (int i = 0; i < 500; ++i) {  // until it answers
    if (auto r = c.Get("/openapi.json"); r && r->status == 200) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

RunningServer::~RunningServer() {
  server->stop();
  thread.join();
}

httplib::Client RunningServer::client() const {
  httplib::Client c("127.0.0.1", port);
  c.set_keep_alive(true);
  c.set_tcp_nodelay(true);  // a POST's header and body go out at once
  c.set_read_timeout(10, 0);
  return c;
}

std::string rawRequest(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string out;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::send(fd, request.data(), request.size(), MSG_NOSIGNAL) == ssize_t(request.size())) {
    char buf[4096];
    for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) out.append(buf, std::size_t(n));
  }
  ::close(fd);
  return out;
}

std::string base64Decode(const std::string& in) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::string out;
  int bits = 0;
  std::uint32_t acc = 0;
  for (char c : in) {
    const int v = value(c);
    if (v < 0) continue;
    acc = (acc << 6) | std::uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += char((acc >> bits) & 0xff);
    }
  }
  return out;
}

long memoryKb() {
#if TG_LIVE_HEAP
  return static_cast<long>(__sanitizer_get_current_allocated_bytes() / 1024);
#else
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
#endif
}

const char* memoryMeasure() { return TG_LIVE_HEAP ? "live heap (ASan)" : "VmRSS"; }

}  // namespace tg::test
