#include "support/cesium.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <vector>

#include "support/support.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#pragma GCC diagnostic ignored "-Wcast-qual"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wuseless-cast"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wcast-align"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#pragma GCC diagnostic ignored "-Wnull-dereference"
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb/stb_image.h>
#pragma GCC diagnostic pop

namespace fs = std::filesystem;

namespace tg::test {

namespace {

fs::path toolsDir() { return sourceDir() / "tools"; }

// `theatergen view target --port 0`, its stdout+stderr on a pipe.
struct Server {
  pid_t pid = -1;
  int fd = -1;
  std::string log;
  ~Server() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      int status = 0;
      waitpid(pid, &status, 0);
    }
    if (fd >= 0) close(fd);
  }
};

bool startServer(Server& s, const fs::path& target, const std::vector<std::string>& more) {
  int p[2];
  if (pipe(p) != 0) return false;
  s.pid = fork();
  if (s.pid == 0) {
    dup2(p[1], 1);
    dup2(p[1], 2);
    close(p[0]);
    close(p[1]);
    std::vector<std::string> args = {theatergenExe().string(), "view", target.string(), "--port", "0"};
    args.insert(args.end(), more.begin(), more.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(p[1]);
  s.fd = p[0];
  return s.pid > 0;
}

// Reads the server's output until it prints its URL (or exits, or 30 s pass).
std::string waitForUrl(Server& s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd pfd{s.fd, POLLIN, 0};
    if (poll(&pfd, 1, 200) > 0) {
      char buf[1024];
      const ssize_t n = read(s.fd, buf, sizeof buf);
      if (n <= 0) return {};
      s.log.append(buf, static_cast<std::size_t>(n));
      const auto at = s.log.find("http://127.0.0.1:");
      if (at != std::string::npos) {
        const auto end = s.log.find_first_of(" \n", at);
        if (end != std::string::npos) return s.log.substr(at, end - at);
      }
    }
  }
  return {};
}

}  // namespace

std::string cesiumUnavailable() {
  std::error_code ec;
  if (!fs::exists("/usr/bin/chromium", ec)) return "no /usr/bin/chromium (apt-get install chromium; scripts/setup.sh)";
  if (run({"node", "--version"}) != 0) return "no node on the PATH (scripts/setup.sh)";
  for (const char* m : {"playwright-core", "cesium"})
    if (!fs::exists(toolsDir() / "node_modules" / m / "package.json", ec))
      return std::string("tools/node_modules/") + m + " is missing (npm ci in tools/; scripts/setup.sh)";
  if (!fs::exists(theatergenExe(), ec)) return "theatergen is not built";
  return {};
}

CesiumCheck cesiumCheck(const fs::path& target, const CesiumCheckOptions& options) {
  CesiumCheck r;
  Server server;
  if (!startServer(server, target, options.viewArgs)) {
    r.output = "cannot start theatergen view";
    return r;
  }
  r.url = waitForUrl(server);
  if (r.url.empty()) {
    r.output = "theatergen view printed no URL:\n" + server.log;
    return r;
  }
  std::vector<std::string> argv = {"node",      (toolsDir() / "cesium-check.mjs").string(), r.url, "--timeout",
                                   std::to_string(options.timeoutMs), "--width", std::to_string(options.width), "--height",
                                   std::to_string(options.height)};
  if (!options.screenshot.empty()) argv.insert(argv.end(), {"--screenshot", options.screenshot.string()});
  if (!options.click.empty()) argv.insert(argv.end(), {"--click", options.click});
  if (!options.clickWorld.empty()) argv.insert(argv.end(), {"--click-world", options.clickWorld});
  if (!options.backdrop) argv.insert(argv.end(), {"--backdrop", "off"});
  if (!options.los.empty()) argv.insert(argv.end(), {"--los", options.los});
  if (!options.losScreenshot.empty()) argv.insert(argv.end(), {"--los-screenshot", options.losScreenshot.string()});
  argv.insert(argv.end(), options.checkArgs.begin(), options.checkArgs.end());
  if (options.range > 0) argv.insert(argv.end(), {"--range", std::to_string(options.range)});
  if (options.landcoverColours) argv.insert(argv.end(), {"--landcover-colours", "on"});
  if (!options.landcoverScreenshot.empty()) argv.insert(argv.end(), {"--landcover-screenshot", options.landcoverScreenshot.string()});
  if (!options.landcoverProperty.empty()) argv.insert(argv.end(), {"--landcover-property", options.landcoverProperty});
  std::string out;
  r.exitCode = run(argv, &out);
  r.output = out;
  // The report is the last line that parses as a JSON object.
  std::size_t end = out.size();
  while (end > 0) {
    const std::size_t start = out.rfind('\n', end - 1);
    const std::string line = out.substr(start == std::string::npos ? 0 : start + 1, end - (start == std::string::npos ? 0 : start + 1));
    if (!line.empty() && line.front() == '{') {
      try {
        r.report = nlohmann::json::parse(line);
        r.ran = true;
        break;
      } catch (const nlohmann::json::exception&) {
      }
    }
    if (start == std::string::npos) break;
    end = start;
  }
  // Collect what the server said (errors serving files show here).
  char buf[4096];
  fcntl(server.fd, F_SETFL, O_NONBLOCK);
  for (ssize_t n; (n = read(server.fd, buf, sizeof buf)) > 0;) server.log.append(buf, static_cast<std::size_t>(n));
  r.output += "\n--- theatergen view:\n" + server.log;
  return r;
}

std::vector<unsigned char> pixelsOf(const fs::path& png, int& w, int& h) {
  int n = 0;
  unsigned char* p = stbi_load(png.string().c_str(), &w, &h, &n, 3);
  if (!p) return {};
  std::vector<unsigned char> out(p, p + std::size_t(w) * std::size_t(h) * 3);
  stbi_image_free(p);
  return out;
}

std::vector<unsigned char> imageRgba(const Gltf& gltf, std::size_t image, int& w, int& h) {
  const auto& img = gltf.json.at("images").at(image);
  if (!img.contains("bufferView")) return {};
  const auto& view = gltf.json.at("bufferViews").at(img["bufferView"].get<std::size_t>());
  const auto& bytes = gltf.bufferBytes(view.value("buffer", std::size_t(0)));
  const std::size_t offset = view.value("byteOffset", std::size_t(0)), length = view.at("byteLength").get<std::size_t>();
  if (offset + length > bytes.size()) return {};
  int n = 0;
  unsigned char* p = stbi_load_from_memory(bytes.data() + offset, int(length), &w, &h, &n, 4);
  if (!p) return {};
  std::vector<unsigned char> out(p, p + std::size_t(w) * std::size_t(h) * 4);
  stbi_image_free(p);
  return out;
}

}  // namespace tg::test
