"""`harness.core.by_content.ContentMemo`: once per content, bounded, nothing kept of a failure."""

from __future__ import annotations

import threading

import pytest

from harness.core.by_content import ContentMemo


def test_a_value_is_computed_once_per_tag_and_pickle_and_the_oldest_goes_first() -> None:
    memo, calls = ContentMemo(2), []

    def compute(x):
        return lambda: calls.append(x) or len(calls)

    assert memo.get("k", {"a": 1.0}, compute(1)) == 1
    assert memo.get("k", {"a": 1.0}, compute(2)) == 1  # remembered
    assert memo.get("k", {"a": -0.0}, compute(3)) == 2  # another content
    assert memo.get("j", {"a": 1.0}, compute(4)) == 3  # another tag; {"a": 1.0} under k goes
    assert memo.get("k", {"a": 1.0}, compute(5)) == 4
    assert calls == [1, 3, 4, 5]


def test_a_failure_is_not_remembered_and_unpicklable_data_is_computed_each_time() -> None:
    memo = ContentMemo(4)
    with pytest.raises(TypeError):
        memo.get("k", {"a": 1}, lambda: (_ for _ in ()).throw(TypeError("no")))
    assert memo.get("k", {"a": 1}, lambda: "now") == "now"
    lock = threading.Lock()  # pickle refuses it
    assert [memo.get("k", lock, lambda n=n: n) for n in range(3)] == [0, 1, 2]
