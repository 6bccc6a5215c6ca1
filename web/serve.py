"""Serves a folder on 127.0.0.1 with the MIME types the web build needs (application/wasm, so
the browser compiles the wasm while it downloads), and a file's precompressed copy (.br, .gz)
where the browser accepts it. Usage: serve.py DIR [PORT]; PORT 0 picks a free one and prints
it."""

import functools
import http.server
import os
import sys


class Handler(http.server.SimpleHTTPRequestHandler):
    extensions_map = {
        **http.server.SimpleHTTPRequestHandler.extensions_map,
        ".wasm": "application/wasm",
        ".js": "text/javascript",
        ".html": "text/html",
    }

    def send_head(self):
        """A file with a precompressed copy beside it (FILE.br, FILE.gz: web/build.sh makes
        them) is sent compressed to a browser that accepts the encoding, brotli first."""
        path = self.translate_path(self.path)
        accepted = self.headers.get("Accept-Encoding", "")
        for suffix, encoding in ((".br", "br"), (".gz", "gzip")):
            packed = path + suffix
            if encoding in accepted and os.path.isfile(packed):
                try:
                    f = open(packed, "rb")
                except OSError:
                    break
                self.send_response(200)
                self.send_header("Content-Type", self.guess_type(path))
                self.send_header("Content-Encoding", encoding)
                self.send_header("Content-Length", str(os.fstat(f.fileno()).st_size))
                self.send_header("Vary", "Accept-Encoding")
                self.end_headers()
                return f
        return super().send_head()

    def log_message(self, format, *args):  # quiet: one line per request is noise here
        pass


def server(directory, port=0):
    """A ThreadingHTTPServer for `directory` on 127.0.0.1:`port` (0: a free port)."""
    handler = functools.partial(Handler, directory=directory)
    return http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)


if __name__ == "__main__":
    s = server(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 8080)
    print(f"serving {sys.argv[1]} on http://127.0.0.1:{s.server_address[1]}/", flush=True)
    try:
        s.serve_forever()
    except KeyboardInterrupt:
        pass
