"""The named seed examples that `harness reproduce` knows."""

from __future__ import annotations

from harness.reproduce.output_feedback_examples import AEROELASTIC_GTM, WING_ROCK_OUTPUT_FEEDBACK
from harness.reproduce.scenario import Scenario

SCENARIOS: dict[str, Scenario] = {
    s.name: s for s in (
        WING_ROCK_OUTPUT_FEEDBACK,
        AEROELASTIC_GTM,
    )
}
