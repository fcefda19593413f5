"""Template plug-in law for the AirSTAR harness (entry point ``example_lqr_pi``)."""

from airstar_example_law.law import ExampleLQRPI, make_law

__all__ = ["ExampleLQRPI", "make_law"]
