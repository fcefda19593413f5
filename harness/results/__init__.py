"""Results: what a recorded run and a result set say - metrics, verdicts, reports, goldens.

`metrics` (run metrics from a recorded history), `report` (tables, plots, JSON, goldens,
JUnit), `airstar_readings` (the seed's AirSTAR findings under each reading).

May import: `harness.core`, `harness.aircraft`, `harness.cards`, `harness.link`,
`harness.flight`.
"""
