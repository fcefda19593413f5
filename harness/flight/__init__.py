"""Flight: a card's runs flown at its condition, over the link or in-process, and recorded.

`condition` (a card's trim, design and fault-scaling data, and each controller's design),
`design` and `design_cache` (the AirSTAR design at a flight condition, computed once per
content), `seed_channels` (the design with the seed's Section 4.7 channel set), `plan` (a
card compiled into what a flight reads, frame by frame), `card_aircraft` (the aircraft side:
JSBSim with faults, latencies, gusts and sensor errors), `laws` (hosting control laws),
`ground` (the ground control process), `closed_loop` (the frame loop), `runner` (one
controller of a card flown and recorded; its metrics are the caller's `Measure`), `record`
(Parquet histories and manifests), `stability` (divergence seen while flying), `pacing`,
`pilot`, `announce`, `live_display`, `outside_view` (real-time and piloted runs).

May import: `harness.core`, `harness.aircraft`, `harness.cards`, `harness.link`,
`controllers`.
"""
