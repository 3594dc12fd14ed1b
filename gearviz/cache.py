"""A small thread-safe LRU cache bounded by entry count and by the bytes of the numpy arrays it holds."""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

__all__ = ["BoundedCache", "nbytes"]


def nbytes(obj: Any, _depth: int = 0) -> int:
    """Bytes held by the numpy arrays reachable from ``obj`` (dataclasses, mappings, sequences)."""
    if _depth > 4:
        return 0
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return sum(nbytes(getattr(obj, f.name), _depth + 1) for f in dataclasses.fields(obj))
    if isinstance(obj, dict):
        return sum(nbytes(v, _depth + 1) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(nbytes(v, _depth + 1) for v in obj)
    return 64


class BoundedCache:
    """LRU mapping with at most ``max_entries`` entries and ``max_bytes`` of array data.

    ``get_or_compute(key, fn)`` returns the cached value or computes it (outside the lock, so two
    sessions asking for different things do not wait on each other) and stores it.
    """

    def __init__(self, max_entries: int = 256, max_bytes: int = 512 * 2**20, name: str = "") -> None:
        self.max_entries = max_entries
        self.max_bytes = max_bytes
        self.name = name
        self._data: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        return len(self._data)

    @property
    def bytes(self) -> int:
        return self._bytes

    def __contains__(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._data

    def get_or_compute(self, key: Hashable, fn: Callable[[], T]) -> T:
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                self.hits += 1
                return self._data[key][0]
            self.misses += 1
        value = fn()
        size = nbytes(value)
        with self._lock:
            if key not in self._data:
                self._data[key] = (value, size)
                self._bytes += size
            while self._data and (len(self._data) > self.max_entries or self._bytes > self.max_bytes):
                _, (_, s) = self._data.popitem(last=False)
                self._bytes -= s
        return value

    def clear(self) -> None:
        with self._lock:
            self._data.clear()
            self._bytes = 0
            self.hits = self.misses = 0
