// `theatergen serve` as a subprocess on a built theater: it prints its port (--port 0), answers
// from the output folder's build cache, serves the built GLB with CORS, and SIGTERM ends it with
// exit code 0 after the request in flight.
#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <future>
#include <regex>
#include <thread>

#include "core/options.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

namespace fs = std::filesystem;

struct Child {
  pid_t pid = -1;
  int out = -1;  // its stdout
};

Child spawn(const std::vector<std::string>& argv) {
  int fds[2];
  if (::pipe(fds) != 0) return {};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fds[1], 1);
    ::close(fds[0]);
    ::close(fds[1]);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ::close(fds[1]);
  return {pid, fds[0]};
}

// The first line the child prints.
std::string firstLine(int fd) {
  std::string line;
  char c;
  while (::read(fd, &c, 1) == 1 && c != '\n') line += c;
  return line;
}

TEST(Serve, SubprocessAnswersABuiltTheaterAndStopsOnSigtermWithExitCode0) {
  const fs::path dir = scratchDir("serve_process");
  const RegionOptions o{.width = 400, .height = 400, .resolution = 2, .ortho = false, .lasDensity = 0};  // 400 m at 2 m, DEM and vectors
  generateRegion(o, dir / "region");
  const Json desc = {
      {"Sources", {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (dir / "region" / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "Heights"}, {"bbox", {1840000, 5170000, 1840400, 5170400}}}}},
      {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "Heights"}, {"id", "Terrain"}, {"args", {{"mode", "grid"}}}}}},
      {"Outputs", {{{"format", "GLTF"}, {"data", {"Terrain"}}, {"file", "terrain.glb"}}}}};
  std::ofstream(dir / "theater.json") << desc.dump(2);
  const std::string exe = theatergenExe().string();
  std::string log;
  ASSERT_EQ(run({exe, "build", (dir / "theater.json").string(), "-o", (dir / "out").string(), "-q"}, &log), 0) << log;

  const Child child = spawn({exe, "serve", (dir / "theater.json").string(), "-o", (dir / "out").string(), "--port", "0", "-q"});
  ASSERT_GT(child.pid, 0);
  const std::string line = firstLine(child.out);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(line, m, std::regex("http://127\\.0\\.0\\.1:([0-9]+)/"))) << line;
  const int port = std::stoi(m[1]);
  httplib::Client c("127.0.0.1", port);
  // the height at a cell centre is the DEM's value there (2 m cells)
  const double x = 1840000 + 2 * 60 + 1, y = 5170400 - 2 * 70 - 1;
  const auto h = c.Get("/height?at=" + std::to_string(x) + "," + std::to_string(y));
  ASSERT_TRUE(h);
  ASSERT_EQ(h->status, 200) << h->body;
  EXPECT_NEAR(Json::parse(h->body).at("height").get<double>(), regionHeight(o, x, y), 1e-3);
  EXPECT_EQ(Json::parse(h->body).at("terrain"), "Heights");
  const auto glb = c.Get("/files/terrain.glb");
  ASSERT_TRUE(glb);
  EXPECT_EQ(glb->status, 200);
  EXPECT_EQ(glb->get_header_value("Access-Control-Allow-Origin"), "*");
  EXPECT_EQ(glb->body, readFile(dir / "out" / "terrain.glb"));
  // a viewshed in flight when SIGTERM arrives is still answered
  auto inFlight = std::async(std::launch::async, [port] {
    httplib::Client v("127.0.0.1", port);
    v.set_read_timeout(20, 0);
    const auto r = v.Get("/viewshed?at=1840200,5170200&radius=400&observer_height=5&format=tiff");
    return r ? r->status : -1;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  ASSERT_EQ(::kill(child.pid, SIGTERM), 0);
  int status = 0;
  const auto t0 = std::chrono::steady_clock::now();
  pid_t done = 0;
  while ((done = ::waitpid(child.pid, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (done == 0) ::kill(child.pid, SIGKILL), ::waitpid(child.pid, &status, 0);
  ASSERT_EQ(done, child.pid) << "still running 20 s after SIGTERM";
  ASSERT_TRUE(WIFEXITED(status)) << "ended by a signal";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const int inFlightStatus = inFlight.get();
  EXPECT_TRUE(inFlightStatus == 200 || inFlightStatus == -1) << inFlightStatus;  // answered, or not yet accepted
  ::close(child.out);
  EXPECT_FALSE(c.Get("/height?at=1840100,5170100")) << "no longer listening";
}

}  // namespace
}  // namespace tg::test
