"""rodopt.cache.Built: the one cache of built problems (variational and shooting)."""

from rodopt.cache import Built


def test_least_recently_used_goes_first_and_kept_ones_cost_nothing():
    built = []
    cache = Built(2)

    def make(k):
        return lambda: built.append(k) or k.upper()

    assert cache.get("a", make("a"))[0] == "A"
    cache.get("b", make("b"))
    value, seconds = cache.get("a", make("a"))  # kept: not built again, a is now the newest
    assert value == "A" and seconds == 0.0
    cache.get("c", make("c"))  # drops b, the least recently used
    assert "a" in cache and "c" in cache and "b" not in cache and len(cache) == 2
    assert cache.get("b", make("b"))[1] > 0
    assert built == ["a", "b", "c", "b"]
