"""Aircraft sub-commands: trim, linearize, generate-model (filled in with the T2 model)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register the aircraft sub-commands."""
