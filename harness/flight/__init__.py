"""Flight: a card's runs flown at its condition, over the link or in-process, recorded and
measured.

`condition` (a card's trim, design and fault-scaling data, each controller's design, and a
dispersed run's off-trim start), `design` and `design_cache` (the AirSTAR design at a flight
condition, computed once per content), `seed_channels` (the design with the seed's Section
4.7 channel set), `plan` (a card compiled into what a flight reads, frame by frame), `faults`
(what a card's faults do in flight), `link_faults` (a card's link faults compiled into what
each end of the link receives), `card_aircraft` (the aircraft side: JSBSim with faults,
latencies, gusts and sensor errors), `control_link` (the law as the aircraft reaches it:
which ground, the session start, one call a frame), `closed_loop` (the frame loop), `runner`
(one controller of a card flown, recorded and measured), `record` (Parquet histories and
manifests),
`metrics` (what a recorded history measures), `stability` (divergence seen while flying),
`pacing`, `pilot`, `announce`, `live_display`, `outside_view` (real-time and piloted runs).

May import: `harness.core`, `harness.aircraft`, `harness.cards`, `harness.link`,
`harness.ground`, `controllers`.
"""
