"""The aircraft side's C fast paths: `frame`, the module `harness.aircraft._frame` (`sense`,
`direction_cosines`, JSBSim's property calls of a frame, the finite and limit checks), or
None when it is not built or is turned off (`FRAME_ERROR` says why; `harness.core.native`).
Callers read `fast_paths.frame` at the call, so a test can turn it off in one place."""

from __future__ import annotations

from harness.core import native

frame, FRAME_ERROR = native.load("harness.aircraft._frame")
