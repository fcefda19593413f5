"""The harness's JSON output: `cached_file_text` is `file_text` for every content, and a
changed document (in place or not) is never answered with the text of the old one."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from harness.core import jsonio


def test_cached_file_text_is_file_text_and_follows_every_change() -> None:
    doc = {"A": [[1.0, 0.5], [0.0, -2.0]], "gain": 0.0, "name": "t2", "n": 3,
           "arr": np.array([0.1, 2.0]), "flags": (True, None)}
    assert jsonio.cached_file_text(doc) == jsonio.file_text(doc)
    assert jsonio.cached_file_text(doc) == jsonio.file_text(doc)  # the remembered one
    changes = [
        lambda d: d.__setitem__("gain", -0.0),                    # sign of a zero
        lambda d: d["A"][1].__setitem__(0, float("nan")),         # NaN -> null
        lambda d: d["A"][0].__setitem__(1, 0.5000000000000001),   # last bit
        lambda d: d.__setitem__("n", 3.0),                        # int -> float
        lambda d: d.__setitem__("arr", np.array([0.1, 2.0], dtype=np.float32)),
        lambda d: d.update({"name": d.pop("name")}),              # key order
    ]
    seen = {jsonio.file_text(doc)}
    for change in changes:
        change(doc)
        text = jsonio.cached_file_text(doc)
        assert text == jsonio.file_text(doc)
        seen.add(text)
    assert len(seen) == len(changes) + 1


def test_cached_file_text_of_what_pickle_refuses_is_encoded_anew() -> None:
    doc = {"lock": threading.Lock(), "x": 1.0}
    assert jsonio.cached_file_text({"x": 1.0}) == jsonio.file_text({"x": 1.0})
    with pytest.raises(TypeError, match="lock"):  # file_text's own error, not the cache's
        jsonio.cached_file_text(doc)
