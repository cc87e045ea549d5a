"""Bounded scene cache (LRU + TTL) so grounding and tracking can refer to a scene by id."""

from __future__ import annotations

import threading
import time
import uuid
from collections import OrderedDict
from typing import Generic, TypeVar

T = TypeVar("T")


class SceneCache(Generic[T]):
    def __init__(self, max_entries: int = 16, ttl_s: float = 600.0) -> None:
        self.max_entries = max_entries
        self.ttl_s = ttl_s
        self._items: OrderedDict[str, tuple[float, T]] = OrderedDict()
        self._lock = threading.Lock()

    def put(self, value: T) -> str:
        key = uuid.uuid4().hex
        with self._lock:
            self._evict(time.monotonic())
            self._items[key] = (time.monotonic(), value)
            while len(self._items) > self.max_entries:
                self._items.popitem(last=False)
        return key

    def get(self, key: str) -> T | None:
        with self._lock:
            now = time.monotonic()
            self._evict(now)
            item = self._items.get(key)
            if item is None:
                return None
            self._items.move_to_end(key)
            return item[1]

    def __len__(self) -> int:
        with self._lock:
            self._evict(time.monotonic())
            return len(self._items)

    def _evict(self, now: float) -> None:
        expired = [k for k, (t, _) in self._items.items() if now - t > self.ttl_s]
        for k in expired:
            del self._items[k]
