#pragma once
// Serving a built output folder over cpp-httplib, shared by `theatergen view` and `theatergen
// serve`: only regular files inside the folder (no "..", no symbolic link out of it), the MIME
// types of theater files, quantized-mesh tiles with their gzip Content-Encoding.
#include <httplib.h>

#include <filesystem>
#include <string>

namespace tg::serve {

// The MIME types of glTF, 3D Tiles and quantized-mesh files. Types with a charset parameter are
// served as they are: Debian's httplib compresses "application/javascript" and
// "application/json" with brotli on the fly otherwise (~20 s for the 5.8 MB Cesium.js here).
void setTheaterMimeTypes(httplib::Server& server);

// The file `urlPath` (under `prefix`, e.g. "/data/tileset.json") names inside `served` (an
// absolute, canonical folder); empty when it is outside the folder (through ".." or a symbolic
// link) or exists and is not a regular file.
std::filesystem::path fileInside(const std::filesystem::path& served, const std::string& prefix, const std::string& urlPath);

// Mounts `folder` at `prefix` ("/data"). Throws tg::Error when the folder cannot be mounted.
void mountFolder(httplib::Server& server, const std::string& prefix, const std::filesystem::path& folder);

// For the pre-routing handler: answers 403 (with `refused` as the body, of `type`) and returns
// true for a path under `prefix` that fileInside refuses in `served` (absolute, canonical).
bool refuseOutside(const std::filesystem::path& served, const std::string& prefix, const httplib::Request& req, httplib::Response& res,
                   const std::string& refused = "outside the served folder, or not a regular file", const std::string& type = "text/plain");

// For a served file's response: "Content-Encoding: gzip" on a gzip-compressed quantized-mesh
// .terrain tile (tiles/quantized_mesh.hpp stores them compressed), as a terrain server does.
void fileEncoding(const std::filesystem::path& folder, const std::string& prefix, const httplib::Request& req, httplib::Response& res);

// Binds the server to host:port (0: any free port) with SO_REUSEADDR and without httplib's default
// SO_REUSEPORT (a second server on a port in use fails instead of sharing its requests), and a
// listen backlog of SOMAXCONN instead of httplib's 5. Returns the port; throws tg::Error when it
// cannot be bound.
int bindTo(httplib::Server& server, const std::string& host, int port);

}  // namespace tg::serve
