"""A plug-in module whose import fails, as a law with a missing runtime would."""

import simulink_generated_runtime  # noqa: F401  (does not exist)


def make_law(design):  # pragma: no cover - never reached
    raise AssertionError
