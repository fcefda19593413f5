"""Flight: a card's runs flown at its condition, over the link or in-process, and recorded.

`design` and `design_cache` (the AirSTAR design at a flight condition, computed once per
content), `laws` (naming and hosting control laws), `ground` (the ground control process),
`closed_loop` (the frame loop), `runner` (a card's controllers flown, recorded, judged),
`record` (Parquet histories and manifests), `stability` (divergence seen while flying),
`pacing`, `pilot`, `announce`, `live_display`, `outside_view` (real-time and piloted runs),
`replay` (a recorded run flown again).

May import: `harness.core`, `harness.aircraft`, `harness.cards`, `harness.link`,
`controllers`.
"""
