"""Fixtures of the VLM tests: the offline model (loaded once) and a real HTTP server on
127.0.0.1 that speaks the OpenAI chat-completions wire format, with scripted faults."""

from __future__ import annotations

import contextlib
import json
import re
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from heven.vlm.offline.backend import OfflineBackend


@pytest.fixture(scope="session")
def offline_backend() -> OfflineBackend:
    return OfflineBackend()


CANDIDATES = re.compile(r'Candidates \(JSON array of \{"id", "text"\}\): (.*)$', re.S)


def model_answer(messages: list[dict]) -> dict:
    """What the fake model answers: scores 1, 1/2, 1/3, ... in candidate order."""
    content = messages[1]["content"]
    user = content if isinstance(content, str) else content[0]["text"]
    found = CANDIDATES.search(user)
    if found:
        ids = [c["id"] for c in json.loads(found.group(1))]
        return {"scores": [{"id": key, "score": 1.0 / (i + 1)} for i, key in enumerate(ids)]}
    if "Observed object" in user:
        return {"is_target": True, "confidence": 0.9}
    if "Parts (JSON array" in user:
        return {"caption": "a table with a mug"}
    return {"category": "keys", "color": "", "material": "", "detail": ""}


class ChatServer:
    """A chat-completions server whose next responses follow `script` (then "ok").

    Behaviours: "ok", "429", "500", "401", "400_schema" and "500_schema" (that
    error if json_schema was asked, as OpenAI-style servers and llama-cpp-python answer),
    "cut" (the connection closes half-way through the body), "half_body" (a complete HTTP
    response whose JSON body is cut in half), "half_json" (the answer's JSON cut in half),
    "slow:S" (answer after S seconds), "no_usage" (no usage block).
    """

    def __init__(self) -> None:
        self.script: list[str] = []
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"
            disable_nagle_algorithm = True

            def log_message(self, *args) -> None:
                pass

            def do_POST(self) -> None:
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                server.requests.append(body)
                server.headers.append({k.lower(): v for k, v in self.headers.items()})
                behaviour = server.script.pop(0) if server.script else "ok"
                # the client may have given up first (a timeout test)
                with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                    server.respond(self, body, behaviour)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_port}/v1"
        self.thread = threading.Thread(target=self.httpd.serve_forever, args=(0.05,), daemon=True)
        self.thread.start()

    def respond(self, handler: BaseHTTPRequestHandler, body: dict, behaviour: str) -> None:
        if behaviour.startswith("slow:"):
            time.sleep(float(behaviour.split(":")[1]))
        status, payload = 200, None
        if behaviour in ("429", "500", "401"):
            status = int(behaviour)
            payload = {"error": {"message": f"scripted {behaviour}", "type": "server_error"}}
        elif (
            behaviour in ("400_schema", "500_schema")
            and body["response_format"]["type"] == "json_schema"
        ):
            status = int(behaviour[:3])
            payload = {"error": {"message": "response_format.type: json_schema not allowed"}}
        if payload is None:
            text = json.dumps(model_answer(body["messages"]))
            if behaviour == "half_json":
                text = text[: len(text) // 2]
            payload = {
                "id": "chatcmpl-1",
                "object": "chat.completion",
                "created": 0,
                "model": body["model"],
                "choices": [
                    {
                        "index": 0,
                        "message": {"role": "assistant", "content": text},
                        "finish_reason": "stop",
                    }
                ],
            }
            if behaviour != "no_usage":
                payload["usage"] = {
                    "prompt_tokens": 100,
                    "completion_tokens": 20,
                    "total_tokens": 120,
                }
        data = json.dumps(payload).encode()
        if behaviour == "half_body":
            data = data[: len(data) // 2]
        handler.send_response(status)
        handler.send_header("Content-Type", "application/json")
        handler.send_header("Content-Length", str(len(data)))
        handler.end_headers()
        if behaviour == "cut":
            handler.wfile.write(data[: len(data) // 2])
            handler.wfile.flush()
            handler.close_connection = True
            return
        handler.wfile.write(data)

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture
def chat_server():
    server = ChatServer()
    yield server
    server.close()
