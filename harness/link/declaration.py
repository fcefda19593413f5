"""What a ground program declares it hosts: the law's name and digests of its design and
parameters (docs/link-protocol.md, "Session control").

The ground sends it with every session-start acknowledgement, as MAV_SEVERITY_INFO STATUSTEXT
chunks of the text ``law=NAME design=HEX params=HEX`` (HEX: 64 lower-case hex digits of
SHA-256). The aircraft side compares it with the run's own controller before frame 0.

* design digest: SHA-256 of the design file's bytes as the ground read them (the harness
  writes each run's design.json and gives that file to the ground);
* params digest: SHA-256 of the parameters as canonical JSON: keys sorted, every number a
  float (Python's shortest round-trip repr), lists for sequences, no spaces; no parameters
  is ``{}``.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import asdict, dataclass
from pathlib import Path

from harness.core.inputfiles import MAX_JSON_BYTES, read_capped

_HEX64 = r"[0-9a-f]{64}"
_TEXT = re.compile(rf"law=(\S{{1,200}}) design=({_HEX64}) params=({_HEX64})")


def design_digest(raw: bytes) -> str:
    """SHA-256 (hex) of a design file's bytes."""
    return hashlib.sha256(raw).hexdigest()


def design_file_digest(path: str | Path) -> str:
    """SHA-256 (hex) of the design file at `path`; one-line HarnessError if unreadable."""
    return design_digest(read_capped(path, "design", MAX_JSON_BYTES))


def canonical_params(params: dict | None) -> str:
    """The law's parameters as canonical JSON (see the module docstring); ints and floats
    alike (a gain of 2 is a gain of 2.0)."""
    data = {k: [float(x) for x in v] if isinstance(v, list | tuple) else float(v)
            for k, v in (params or {}).items()}
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def params_digest(params: dict | None) -> str:
    """SHA-256 (hex) of `canonical_params(params)`."""
    return hashlib.sha256(canonical_params(params).encode()).hexdigest()


@dataclass(frozen=True)
class LawDeclaration:
    """The law a ground hosts: its name, SHA-256 of its design file and of its parameters."""

    law: str
    design_sha256: str
    params_sha256: str

    @classmethod
    def of(cls, law: str, design_raw: bytes, params: dict | None) -> LawDeclaration:
        return cls(law, design_digest(design_raw), params_digest(params))

    def text(self) -> str:
        return f"law={self.law} design={self.design_sha256} params={self.params_sha256}"

    @classmethod
    def parse(cls, text: str) -> LawDeclaration | None:
        """The declaration in `text`, or None if `text` is not one."""
        m = _TEXT.fullmatch(text)
        return None if m is None else cls(*m.groups())

    def to_dict(self) -> dict:
        return asdict(self)

    def mismatch(self, expected: LawDeclaration) -> str | None:
        """One line saying how this (the ground's) differs from `expected` (the run's), or
        None when they are the same."""
        if self == expected:
            return None
        if self.law != expected.law:
            return f"hosts law {self.law!r}, not the run's {expected.law!r}"
        what = [f"{name} (sha256 {mine[:12]}..., the run's {theirs[:12]}...)"
                for name, mine, theirs in (
                    ("design", self.design_sha256, expected.design_sha256),
                    ("parameters", self.params_sha256, expected.params_sha256))
                if mine != theirs]
        return f"hosts law {self.law!r} with another {' and '.join(what)}"
