"""Built objects kept while they are used: the problems of the variational and the shooting
models cost a CasADi construction each (seconds at 10^5 elements), so the last few are kept
and the least recently used goes first."""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import Callable, Generic, Hashable, TypeVar

T = TypeVar("T")


class Built(Generic[T]):
    """At most ``size`` objects by key, least recently used dropped first."""

    def __init__(self, size: int):
        self.size = size
        self._items: OrderedDict[Hashable, T] = OrderedDict()

    def get(self, key: Hashable, build: Callable[[], T]) -> tuple[T, float]:
        """The object of ``key`` and the seconds spent building it now (0 when it was kept)."""
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key], 0.0
        t0 = time.perf_counter()
        item = build()
        seconds = time.perf_counter() - t0
        self._items[key] = item
        while len(self._items) > self.size:
            self._items.popitem(last=False)
        return item, seconds

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items

    def clear(self) -> None:
        """Forget every object (as in a new process)."""
        self._items.clear()
