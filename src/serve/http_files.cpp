// Serving an output folder (serve/http_files.hpp).
#include "serve/http_files.hpp"

#include <algorithm>
#include <fstream>
#include <memory>

#include "core/diagnostics.hpp"

namespace tg::serve {
namespace fs = std::filesystem;

void setTheaterMimeTypes(httplib::Server& server) {
  server.set_file_extension_and_mimetype_mapping("js", "application/javascript; charset=utf-8");
  server.set_file_extension_and_mimetype_mapping("mjs", "application/javascript; charset=utf-8");
  server.set_file_extension_and_mimetype_mapping("json", "application/json; charset=utf-8");
  server.set_file_extension_and_mimetype_mapping("glb", "model/gltf-binary");
  server.set_file_extension_and_mimetype_mapping("gltf", "model/gltf+json");
  server.set_file_extension_and_mimetype_mapping("b3dm", "application/octet-stream");
  server.set_file_extension_and_mimetype_mapping("subtree", "application/octet-stream");
  server.set_file_extension_and_mimetype_mapping("terrain", "application/vnd.quantized-mesh");
}

fs::path fileInside(const fs::path& served, const std::string& prefix, const std::string& urlPath) {
  if (urlPath.rfind(prefix, 0) != 0) return {};
  std::error_code err;
  const fs::path file = fs::weakly_canonical(served / fs::path(urlPath.substr(prefix.size())).relative_path(), err);
  const auto [a, b] = std::mismatch(served.begin(), served.end(), file.begin(), file.end());
  if (err || a != served.end() || (fs::exists(file, err) && !fs::is_regular_file(file, err))) return {};
  return file;
}

void mountFolder(httplib::Server& server, const std::string& prefix, const fs::path& folder) {
  if (!server.set_mount_point(prefix, folder.string())) throw Error("cannot serve '" + folder.string() + "'", "give an existing folder");
}

bool refuseOutside(const fs::path& served, const std::string& prefix, const httplib::Request& req, httplib::Response& res, const std::string& refused,
                   const std::string& type) {
  const std::string under = prefix + "/";
  if (req.path.rfind(under, 0) != 0 || !fileInside(served, under, req.path).empty()) return false;
  res.status = 403;
  res.set_content(refused, type);
  return true;
}

void fileEncoding(const fs::path& folder, const std::string& prefix, const httplib::Request& req, httplib::Response& res) {
  const std::string& p = req.path;
  const std::string under = prefix + "/";
  if (res.status != 200 || p.rfind(under, 0) != 0 || p.size() <= under.size() + 8 || p.compare(p.size() - 8, 8, ".terrain") != 0) return;
  std::ifstream in(folder / fs::path(p.substr(under.size())).relative_path(), std::ios::binary);
  unsigned char magic[2] = {0, 0};
  in.read(reinterpret_cast<char*>(magic), 2);
  if (in && magic[0] == 0x1f && magic[1] == 0x8b) res.set_header("Content-Encoding", "gzip");
}

int bindTo(httplib::Server& server, const std::string& host, int port) {
  auto listening = std::make_shared<socket_t>(INVALID_SOCKET);
  server.set_socket_options([listening](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
    *listening = sock;
  });
  int bound = port;
  if (port == 0) bound = server.bind_to_any_port(host);
  else if (!server.bind_to_port(host, port)) bound = -1;
  if (bound <= 0) throw Error("cannot listen on " + host + ":" + std::to_string(port), "choose another --port, or --port 0 for any free one");
  // httplib listens with a backlog of 5: 32 clients connecting at once overflowed it, and a
  // dropped handshake costs a client 1 s and sometimes its request. Listening again sets the
  // backlog (Linux).
  if (*listening != INVALID_SOCKET) ::listen(*listening, SOMAXCONN);
  return bound;
}

}  // namespace tg::serve
