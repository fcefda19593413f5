"""MAVLink 2 signing keys read from a user's file: bounded, regular files only, one-line errors.

Read where a key enters - a card's ``link.key_file``, ``--key`` - and by the link that signs
with it (`harness.link.mavlink2`), so a bad key file is refused before anything flies.
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

MAX_KEY_FILE_BYTES = 4096  # a key file is 64 hex digits or a passphrase: a line, not a document


def load_signing_key(path: str | Path) -> bytes:
    """A 32-byte MAVLink 2 signing key from a file: 64 hex digits, or any passphrase whose
    SHA-256 is the key (MAVProxy's convention). The file must be a regular file (a FIFO or
    device is refused without blocking on it) of at most `MAX_KEY_FILE_BYTES`, UTF-8 text;
    anything else is a one-line ValueError naming the file. The key itself is never in
    a message."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ValueError(f"cannot read signing key file {p}: {exc.strerror}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise ValueError(f"signing key file {p} is not a regular file")
    with os.fdopen(fd, "rb") as fh:
        try:
            raw = fh.read(MAX_KEY_FILE_BYTES + 1)
        except OSError as exc:
            raise ValueError(f"cannot read signing key file {p}: {exc.strerror}") from None
    if len(raw) > MAX_KEY_FILE_BYTES:
        raise ValueError(f"signing key file {p} is larger than {MAX_KEY_FILE_BYTES} bytes "
                         f"(a key is 64 hex digits or a one-line passphrase)")
    try:
        text = raw.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise ValueError(f"signing key file {p} is not UTF-8 text") from None
    if not text:
        raise ValueError(f"signing key file {p} is empty")
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    return key if len(key) == 32 else hashlib.sha256(text.encode()).digest()
