"""The response cache: every language-model exchange stored under a hash of what made it.

An entry is one JSON file named by the SHA-256 of (backend identity, system text, messages,
context digest), so the cache is content-addressed: any machine that renders the same prompt
for the same backend and settings finds the same file, and a model's folder can be committed
and shared. Entries are written to a temporary file and renamed into place, so processes and
threads can share the folder and a kill mid-write leaves no partial entry. Backend errors are
never stored; an answer that failed to parse is stored with status "unparseable", so a rerun
replays the same re-ask chain without calling the backend and never mistakes it for an answer.
A request the server refused as such (HTTP 400, 413, 422: a prompt longer than the model's
context, say) is stored with status "refused": sending it again would be refused again.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import threading
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

ANSWER = "answer"
UNPARSEABLE = "unparseable"
REFUSED = "refused"


@dataclass(frozen=True)
class Reply:
    text: str
    stop_reason: str
    usage: dict[str, int]
    #: What the answer was based on, where a backend can say (the offline one: its ranked
    #: candidates with their evidence and prior), kept beside the answer so that a reader of
    #: the LM records can see why this feature and not the runner-up. Empty for Claude.
    basis: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Entry:
    reply: Reply
    status: str


def exchange_key(
    identity: dict[str, Any], system: str, messages: list[dict[str, str]], context_digest: str
) -> str:
    payload = json.dumps(
        {"identity": identity, "system": system, "messages": messages, "context": context_digest},
        sort_keys=True,
        ensure_ascii=False,
    )
    return hashlib.sha256(payload.encode()).hexdigest()


class ResponseCache:
    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.json"

    def get(self, key: str) -> Entry | None:
        path = self._path(key)
        if not path.exists():
            return None
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
            if record["key"] != key or record["status"] not in (ANSWER, UNPARSEABLE, REFUSED):
                raise ValueError("key or status mismatch")
            return Entry(Reply(**record["reply"]), record["status"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"warning: {path}: corrupt cache entry ignored ({exc})", file=sys.stderr)
            return None

    def put(self, key: str, entry: Entry, **about: Any) -> None:
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        record = {"key": key, "status": entry.status, "reply": asdict(entry.reply), **about}
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")
        try:
            tmp.write_text(json.dumps(record, sort_keys=True, ensure_ascii=False, indent=1))
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
