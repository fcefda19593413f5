"""JSON output of the harness: the one encoder every `--json` and every written JSON file uses.

Strict JSON has no NaN or infinity. A metric that is not finite (a diverged law's RMS error, a
peak of a run that was cut short) is written as `null`; whoever produces such a metric puts the
reason beside it (e.g. `diverged_at` in seconds, a run's verdict), so null never stands alone.
numpy scalars and arrays become plain numbers and lists, tuples become lists, mapping keys
strings. Reading JSON files is `harness.core.inputfiles.read_json_file` (it refuses NaN and
Infinity tokens).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import IO, Any

import numpy as np

from harness.core.by_content import ContentMemo


def json_safe(value: Any) -> Any:
    """A copy of `value` that strict JSON can hold: non-finite floats -> None, numpy -> Python,
    tuples -> lists, mapping keys -> str. Other objects are returned as they are."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        if _finite_floats(value):  # a row of a matrix, a time series: one pass in C
            return list(value)
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def _finite_floats(values: list | tuple) -> bool:
    """Whether every item is a finite Python float (such a list needs no conversion)."""
    return bool(values) and set(map(type, values)) == {float} and all(map(math.isfinite, values))


def dumps(value: Any, **kwargs: Any) -> str:
    """`json.dumps` of `json_safe(value)`; never emits NaN/Infinity (allow_nan=False)."""
    return json.dumps(json_safe(value), allow_nan=False, **kwargs)


def file_text(value: Any) -> str:
    """The text of a JSON file the harness writes (`dumps` and one newline): a design file's
    text, whose bytes the ground's declared design digest is taken of."""
    return dumps(value) + "\n"


_texts = ContentMemo(16)  # a document's file text, by its pickle


def cached_file_text(value: Any) -> str:
    """`file_text(value)` for a document written (or digested) again and again, a design
    once per run: remembered per content (`harness.core.by_content`), so it is encoded once
    per process (the pickle costs about a tenth of the encoding: floats as 8 bytes, not as
    decimal)."""
    return _texts.get("file_text", value, lambda: file_text(value))


def dump(value: Any, fp: IO[str], **kwargs: Any) -> None:
    """`json.dump` of `json_safe(value)` to the text stream `fp`."""
    json.dump(json_safe(value), fp, allow_nan=False, **kwargs)
