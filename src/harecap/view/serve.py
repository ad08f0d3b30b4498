"""Serve a viewer site on 127.0.0.1 (the site also opens from a file; this is for remote use)."""

from __future__ import annotations

import functools
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

from harecap.view.site import CSP


class _Quiet(SimpleHTTPRequestHandler):
    def end_headers(self) -> None:
        """Send the site's Content-Security-Policy with every file (see site.CSP)."""
        self.send_header("Content-Security-Policy", f"{CSP}; frame-ancestors 'none'")
        self.send_header("X-Content-Type-Options", "nosniff")
        super().end_headers()

    def log_message(self, format: str, *args: Any) -> None:
        """Keep the terminal clean: no line per request."""


def site_server(root: Path, port: int = 0) -> ThreadingHTTPServer:
    """An HTTP server for the folder ``root`` on 127.0.0.1 (``port`` 0: any free port).

    Call ``serve_forever()`` on it; ``server_address[1]`` is the port it got.
    """
    handler = functools.partial(_Quiet, directory=str(root))
    return ThreadingHTTPServer(("127.0.0.1", port), handler)
