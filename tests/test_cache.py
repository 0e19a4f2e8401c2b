"""util.cache.BoundedCache: least recently used evicted first, identity-keyed entries."""
import gc
import weakref

import numpy as np
import pytest

from mbs.util.cache import BoundedCache


def counting(value):
    """A compute function that counts its calls."""
    calls = []

    def compute():
        calls.append(1)
        return value
    return compute, calls


def test_a_hit_does_not_compute_again():
    cache = BoundedCache(4)
    compute, calls = counting(42)
    assert cache.get("a", compute) == 42 and cache.get("a", compute) == 42
    assert len(calls) == 1 and "a" in cache and cache["a"] == 42 and len(cache) == 1


def test_least_recently_used_is_evicted_first():
    cache = BoundedCache(3)
    for k in "abc":
        cache.put(k, k.upper())
    cache.get("a", lambda: pytest.fail("a is cached"))    # a is now the most recently used
    cache.put("d", "D")                                   # evicts b, the least recently used
    assert "b" not in cache and all(k in cache for k in "acd") and len(cache) == 3
    cache.put("c", "C2")                                  # putting again refreshes c
    cache.put("e", "E")                                   # evicts a
    assert "a" not in cache and [k in cache for k in "cde"] == [True] * 3
    assert cache["c"] == "C2"


def test_never_more_than_maxsize_and_clear():
    cache = BoundedCache(2)
    for i in range(10):
        cache.get(i, lambda: i * i)
    assert len(cache) == 2 and 8 in cache and 9 in cache
    cache.clear()
    assert len(cache) == 0 and 9 not in cache
    with pytest.raises(ValueError, match="maxsize must be >= 1"):
        BoundedCache(0)


def test_get_for_keys_on_identity_not_value():
    cache = BoundedCache(4)
    a, b = np.zeros(3), np.zeros(3)                       # equal values, two objects
    assert cache.get_for(a, lambda: "a") == "a"
    assert cache.get_for(b, lambda: "b") == "b"
    assert cache.get_for(a, lambda: pytest.fail("a is cached")) == "a"
    assert len(cache) == 2


def test_get_for_with_a_value_key_and_other_objects():
    cache = BoundedCache(8)
    obj, other, another = object(), [1], [1]
    assert cache.get_for(obj, lambda: 1, key=(1.0, 2.0)) == 1
    assert cache.get_for(obj, lambda: 2, key=(1.0, 3.0)) == 2      # another value: another entry
    assert cache.get_for(obj, lambda: pytest.fail("cached"), key=(1.0, 2.0)) == 1
    assert cache.get_for(obj, lambda: 3, others=(other,)) == 3
    assert cache.get_for(obj, lambda: 4, others=(another,)) == 4   # equal, not the same object
    assert cache.get_for(obj, lambda: pytest.fail("cached"), others=(other,)) == 3


def test_an_identity_keyed_entry_keeps_its_objects_alive():
    """Its id() is then never reused for another object while the entry stands."""
    class Thing:
        pass
    cache = BoundedCache(1)
    thing, other = Thing(), Thing()
    ref, ref_other = weakref.ref(thing), weakref.ref(other)
    cache.get_for(thing, lambda: "value", others=(other,))
    del thing, other
    gc.collect()
    assert ref() is not None and ref_other() is not None
    cache.put("x", 1)                                     # evicts the entry: the objects go
    gc.collect()
    assert ref() is None and ref_other() is None
