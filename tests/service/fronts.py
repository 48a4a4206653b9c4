"""HTTP fronts of a live server that forward POSTs, and fail or hold back some of them."""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx

# Generous: the server analyses an upload before it answers, on a loaded machine.
FORWARD_TIMEOUT_S = 120.0


class Front:
    """Forwards every POST to `target`; subclasses refuse some or keep answers back."""

    def __init__(self, target: str) -> None:
        self.target, self.seen = target, 0
        front = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                front.seen += 1
                body = self.rfile.read(int(self.headers["Content-Length"]))
                status = front.refuse(front.seen)
                if status is not None:
                    self.send_response(status)
                    self.send_header("Content-Length", "0")
                    self.end_headers()
                    return
                headers = {k: v for k, v in self.headers.items() if k.lower() != "host"}
                try:
                    r = httpx.post(
                        front.target + self.path,
                        content=body,
                        headers=headers,
                        timeout=FORWARD_TIMEOUT_S,
                    )
                except httpx.TransportError:
                    return  # the server is down: the client sees the connection drop
                if not front.answer(r):
                    return
                self.send_response(r.status_code)
                self.send_header("Content-Type", r.headers["content-type"])
                self.send_header("Content-Length", str(len(r.content)))
                self.end_headers()
                self.wfile.write(r.content)

            def log_message(self, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"

    def refuse(self, n: int) -> int | None:
        """The status to answer the n-th POST with instead of forwarding it (None: forward)."""
        return None

    def answer(self, r: httpx.Response) -> bool:
        """Whether to pass the server's answer on (False: drop the connection)."""
        return True

    def start(self) -> None:
        """Serve in a background thread."""
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def stop(self) -> None:
        """Stop serving."""
        self.httpd.shutdown()


class Flaky(Front):
    """Answers 503 to the first `failures` POSTs, then forwards them."""

    def __init__(self, target: str, failures: int) -> None:
        super().__init__(target)
        self.failures = failures

    def refuse(self, n: int) -> int | None:
        return 503 if n <= self.failures else None


class Holding(Front):
    """Once armed, forwards the next POST and keeps its answer back until released."""

    def __init__(self, target: str) -> None:
        super().__init__(target)
        self.armed = False
        self.answered = threading.Event()  # the server has answered the held request
        self.released = threading.Event()

    def answer(self, r: httpx.Response) -> bool:
        if not self.armed:
            return True
        self.armed = False
        self.answered.set()
        self.released.wait(FORWARD_TIMEOUT_S)
        return False

    def stop(self) -> None:
        self.released.set()
        super().stop()
