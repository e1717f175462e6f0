"""A local HTTP server that speaks enough of the Anthropic Messages API, or of OpenAI's chat
completions, to test the clients.

Each test queues the responses the server gives, in order: (status, body dict or raw bytes,
delay in seconds), or gives a responder that makes one from each request's body. Requests are
recorded for inspection.
"""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


def message(text: str, stop_reason: str = "end_turn", input_tokens=12, output_tokens=7) -> dict:
    return {
        "id": "msg_test",
        "type": "message",
        "role": "assistant",
        "model": "claude-test",
        "content": [{"type": "text", "text": text}],
        "stop_reason": stop_reason,
        "stop_sequence": None,
        "usage": {"input_tokens": input_tokens, "output_tokens": output_tokens},
    }


def chat_completion(
    text: str | None, finish_reason: str = "stop", prompt_tokens=12, completion_tokens=7
) -> dict:
    return {
        "id": "chatcmpl-test",
        "object": "chat.completion",
        "created": 0,
        "model": "gpt-test-2026-01-01",
        "choices": [
            {
                "index": 0,
                "message": {"role": "assistant", "content": text},
                "finish_reason": finish_reason,
            }
        ],
        "usage": {
            "prompt_tokens": prompt_tokens,
            "completion_tokens": completion_tokens,
            "total_tokens": prompt_tokens + completion_tokens,
        },
    }


def model_info(snapshot: str) -> dict:
    """One model, as both APIs' models endpoints describe it (each SDK reads its fields)."""
    return {
        "type": "model",
        "object": "model",
        "id": snapshot,
        "display_name": snapshot,
        "created_at": "2026-01-01T00:00:00Z",
        "created": 0,
        "owned_by": "test",
    }


def error(kind: str, text: str) -> dict:
    return {"type": "error", "error": {"type": kind, "message": text}}


class FakeMessagesAPI:
    def __init__(self, responder=None, models=None, port: int = 0) -> None:
        self.queue: list[tuple[int, object, float]] = []
        self.responder = responder
        #: the models endpoint: name -> the snapshot id it resolves to (others are 404)
        self.models: dict[str, str] = dict(models or {})
        self.model_lookups: list[str] = []
        self.requests: list[dict] = []
        api = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep test output quiet
                pass

            def do_GET(self):
                name = self.path.rsplit("/", 1)[-1]
                api.model_lookups.append(name)
                if name in api.models:
                    self._send(200, model_info(api.models[name]))
                else:
                    self._send(404, error("not_found_error", f"model: {name}"))

            def do_POST(self):
                length = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                api.requests.append(
                    {
                        "path": self.path,
                        "body": body,
                        "key": self.headers.get("x-api-key"),
                        "headers": dict(self.headers),
                    }
                )
                if api.responder is not None:
                    status, payload, delay = 200, api.responder(body), 0.0
                elif api.queue:
                    status, payload, delay = api.queue.pop(0)
                else:
                    status, payload, delay = 500, error("api_error", "nothing queued"), 0.0
                time.sleep(delay)
                self._send(status, payload)

            def _send(self, status: int, payload) -> None:
                data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
                try:
                    self.send_response(status)
                    self.send_header("content-type", "application/json")
                    self.send_header("content-length", str(len(data)))
                    if status in (429, 529):
                        self.send_header("retry-after-ms", "10")
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass

        self.server = ThreadingHTTPServer(("127.0.0.1", port), Handler)  # loopback only
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.server.shutdown()
        self.server.server_close()
