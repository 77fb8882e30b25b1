#!/usr/bin/python3
"""Fault-injecting HTTP server on 127.0.0.1 for the geoserver-source tests (tests/io/test_ows.cpp).

Every request is appended to --log as "METHOD PATH?QUERY". The fault is chosen by the path:
  /ok          a valid grey PNG of the request's WIDTH x HEIGHT (a minimal WMS GetMap)
  /status/N    HTTP status N with the text body "fault server: status N"
  /exception   200 text/xml WMS ServiceExceptionReport (code LayerNotDefined)
  /owsexception 200 text/xml OWS ExceptionReport (code InvalidParameterValue)
  /malformed   200 text/xml that is not well-formed XML
  /badimage    200 image/png whose bytes are not an image
  /slow        sleeps ?delay= seconds (query of the theatergen request is kept: delay via path /slow/SECONDS) then /ok
  /truncated   Content-Length 5000 but 100 bytes of body, then the connection is closed
  /flaky/K     the first K requests with the same query answer 503, then /ok
The chosen port is written to --port-file once the server listens. Stops on SIGTERM.
"""
import argparse
import signal
import struct
import sys
import threading
import time
import zlib
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

counts = {}
lock = threading.Lock()


def png(w, h, value=128):
    raw = b"".join(b"\x00" + bytes([value]) * w for _ in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


class Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    log_file = None

    def log_message(self, format, *args):  # noqa: A002
        pass

    def send(self, status, ctype, body):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Connection", "close")
        self.end_headers()
        self.wfile.write(body)

    def ok(self, q):
        w = int(q.get("WIDTH", ["8"])[0])
        h = int(q.get("HEIGHT", ["8"])[0])
        self.send(200, "image/png", png(w, h))

    def do_POST(self):
        n = int(self.headers.get("Content-Length", "0"))
        self.rfile.read(n)
        self.do_GET()

    def do_GET(self):
        with lock:
            Handler.log_file.write("%s %s\n" % (self.command, self.path))
            Handler.log_file.flush()
        u = urlsplit(self.path)
        q = {k.upper(): v for k, v in parse_qs(u.query, keep_blank_values=True).items()}
        parts = [p for p in u.path.split("/") if p]
        kind = parts[0] if parts else ""
        if kind == "ok":
            self.ok(q)
        elif kind == "status":
            code = int(parts[1])
            self.send(code, "text/plain", ("fault server: status %d" % code).encode())
        elif kind == "exception":
            self.send(200, "application/vnd.ogc.se_xml", b'<?xml version="1.0"?><ServiceExceptionReport version="1.1.1">'
                      b'<ServiceException code="LayerNotDefined">msWMSLoadGetMapParams(): WMS server error. Invalid layer(s) given in the LAYERS parameter.</ServiceException>'
                      b"</ServiceExceptionReport>")
        elif kind == "owsexception":
            self.send(200, "text/xml", b'<?xml version="1.0"?><ows:ExceptionReport xmlns:ows="http://www.opengis.net/ows/1.1" version="1.0.0">'
                      b'<ows:Exception exceptionCode="InvalidParameterValue" locator="typename"><ows:ExceptionText>Feature type nosuch not found</ows:ExceptionText></ows:Exception>'
                      b"</ows:ExceptionReport>")
        elif kind in ("redirect", "offsite"):
            # to /ok on this server, or to the same server named "localhost" (another host)
            host = "" if kind == "redirect" else "http://localhost:%d" % self.server.server_address[1]
            self.send_response(302)
            self.send_header("Location", host + "/ok?" + u.query)
            self.send_header("Content-Length", "0")
            self.send_header("Connection", "close")
            self.end_headers()
        elif kind == "malformed":
            self.send(200, "text/xml", b"<?xml version='1.0'?><ServiceExceptionReport><ServiceException>broken <<<")
        elif kind == "badimage":
            self.send(200, "image/png", b"\x89PNG\r\n\x1a\nthis is not really a png image" * 10)
        elif kind == "slow":
            time.sleep(float(parts[1]) if len(parts) > 1 else 5.0)
            try:
                self.ok(q)
            except OSError:
                pass
        elif kind == "truncated":
            self.send_response(200)
            self.send_header("Content-Type", "image/png")
            self.send_header("Content-Length", "5000")
            self.send_header("Connection", "close")
            self.end_headers()
            self.wfile.write(png(8, 8)[:100])
            self.wfile.flush()
            self.close_connection = True
        elif kind == "endless":
            # an answer that never ends (no Content-Length): only the client's size cap stops it
            self.send_response(200)
            self.send_header("Content-Type", "image/png")
            self.send_header("Connection", "close")
            self.end_headers()
            chunk = b"\0" * 65536
            try:
                for _ in range(16384):  # 1 GiB at most, so a broken client cannot hang the tests
                    self.wfile.write(chunk)
            except OSError:
                pass
            self.close_connection = True
        elif kind == "flaky":
            k = int(parts[1])
            with lock:
                counts[u.query] = counts.get(u.query, 0) + 1
                n = counts[u.query]
            if n <= k:
                self.send(503, "text/plain", b"fault server: busy, try again")
            else:
                self.ok(q)
        else:
            self.send(404, "text/plain", b"fault server: unknown path")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port-file", required=True)
    ap.add_argument("--log", required=True)
    a = ap.parse_args()
    Handler.log_file = open(a.log, "a")
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    httpd.daemon_threads = True
    with open(a.port_file + ".tmp", "w") as f:
        f.write(str(httpd.server_address[1]))
    import os
    os.replace(a.port_file + ".tmp", a.port_file)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    httpd.serve_forever()


if __name__ == "__main__":
    main()
