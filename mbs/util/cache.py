"""One bounded in-process cache for the values the engines and the env reuse between calls.

``functools.lru_cache`` needs hashable arguments; the engines also key values on objects that
are not hashable by value (a linearised vehicle, keyed by identity) or on keys built by hand.
``BoundedCache`` covers both: entries are evicted least recently used beyond ``maxsize``, and an
identity-keyed entry keeps its object alive, so that an ``id()`` is never reused for another
object while the entry stands.
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Any, Callable, Hashable


class BoundedCache:
    """At most ``maxsize`` values, least recently used evicted first.

        cache = BoundedCache(32)
        value = cache.get(key, lambda: expensive(key))
        rows = cache.get_for(lin, lambda: output_rows(lin))   # keyed on the object's identity
        rows = cache.get_for(lin, lambda: output_rows(lin, p), key=geometry)   # and a value
    """

    def __init__(self, maxsize: int):
        if maxsize < 1:
            raise ValueError(f"maxsize must be >= 1, got {maxsize}")
        self.maxsize = maxsize
        self._data: OrderedDict = OrderedDict()

    def get(self, key: Hashable, compute: Callable[[], Any]) -> Any:
        """The value under ``key``, computed by ``compute()`` on first use."""
        if key in self._data:
            self._data.move_to_end(key)
            return self._data[key]
        value = compute()
        self.put(key, value)
        return value

    def get_for(self, obj: Any, compute: Callable[[], Any], key: Hashable = None,
                others: tuple = ()) -> Any:
        """The value for ``obj`` itself (its identity, not its value), for unhashable objects;
        with ``key`` (compared by value) and ``others`` (more objects, by identity too) part of
        what the value is for. The entry keeps ``obj`` and ``others`` alive."""
        objs = (obj,) + tuple(others)
        full = ("id", tuple(id(o) for o in objs), key)
        got = self._data.get(full)
        if got is not None and all(a is b for a, b in zip(got[0], objs)):
            self._data.move_to_end(full)
            return got[1]
        value = compute()
        self.put(full, (objs, value))
        return value

    def put(self, key: Hashable, value: Any) -> None:
        self._data[key] = value
        self._data.move_to_end(key)
        while len(self._data) > self.maxsize:
            self._data.popitem(last=False)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._data

    def __getitem__(self, key: Hashable) -> Any:
        return self._data[key]

    def __len__(self) -> int:
        return len(self._data)

    def clear(self) -> None:
        self._data.clear()
