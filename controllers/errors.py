"""Errors for bad designs and gains: ValueError subclasses whose message is one line."""

from __future__ import annotations


class ControllerInputError(ValueError):
    """Base class: an input to `controllers` that violates a condition of the seed or the design."""


class GainConditionError(ControllerInputError):
    """An adaptive gain outside the seed's conditions (e.g. eq 77: 0 <= Omega_1^T Omega_1 < I)."""


class AllocationError(ControllerInputError):
    """A control allocation that is singular or loses 3-axis moment control after one failure."""


class DesignMismatchError(ControllerInputError):
    """A design that belongs to another aircraft, schema or frame rate."""
