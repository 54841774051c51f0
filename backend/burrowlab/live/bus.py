"""The in-process live bus: the runner publishes, WebSocket clients read at their own pace.

A bounded ring of sequenced messages. Publishing never blocks on readers (the runner must keep its rate); a
reader that falls behind the ring learns it from a gap and carries on from the newest data. The session id
changes with every server start, so a client that reconnects can tell a restart from a short disconnect.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections import deque
from dataclasses import dataclass
from typing import Any

DEFAULT_CAPACITY = 20_000  # about 6 minutes of samples at 50 Hz
RESERVED = frozenset({"seq", "type", "wall_time"})


@dataclass(frozen=True)
class Backlog:
    messages: list[dict[str, Any]]
    gap_from: int | None = None  # first sequence number that was lost, when some were
    gap_to: int | None = None


class LiveBus:
    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        self.session_id = uuid.uuid4().hex
        self._ring: deque[dict[str, Any]] = deque(maxlen=capacity)
        self._seq = 0
        self._lock = threading.Lock()

    @property
    def last_seq(self) -> int:
        return self._seq

    def publish(self, kind: str, **payload: Any) -> int:
        if RESERVED & payload.keys():
            raise ValueError(f"message fields {sorted(RESERVED & payload.keys())} belong to the bus")
        with self._lock:
            self._seq += 1
            self._ring.append({"seq": self._seq, "type": kind, "wall_time": time.time(), **payload})
            return self._seq

    def since(self, seq: int, limit: int = 5000) -> Backlog:
        """Messages after ``seq``; if some of them have left the ring, say which and start at the oldest kept."""
        with self._lock:
            if not self._ring or seq >= self._seq:
                return Backlog([])
            oldest = self._ring[0]["seq"]
            skip = max(0, seq + 1 - oldest)
            messages = [self._ring[i] for i in range(skip, len(self._ring))]
        gap = (seq + 1, oldest - 1) if seq + 1 < oldest else (None, None)
        if len(messages) > limit:  # too far behind: drop to the newest
            gap = (gap[0] or messages[0]["seq"], messages[-limit - 1]["seq"])
            messages = messages[-limit:]
        return Backlog(messages, *gap)
