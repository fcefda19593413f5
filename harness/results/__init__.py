"""Results: what a recorded run and a result set say - metrics, verdicts, reports, goldens.

`metrics` (run metrics from a recorded history), `suite` (cards flown and judged: every
controller measured, the card's criteria evaluated), `result_set` (the per-card results, their
JSON and its verification against the run records), `tables` (Markdown, CSV and HTML tables),
`plots` (four-panel plots, the HTML report), `report_folder` (writes a result set's reports),
`golden` (checks against a golden file, JUnit XML), `replay` (a recorded run flown again and
compared), `airstar_readings` and `damage_readings` (the seed's findings under each reading).

May import: `harness.core`, `harness.aircraft`, `harness.cards`, `harness.link`,
`harness.flight`.
"""
