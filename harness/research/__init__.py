"""The dissertation's research: what reproduces and reads Yucelen (2012) beyond flying cards.

`examples` (the dissertation's own numerical examples on its own plants, with its fixed-step
integrator; no JSBSim), `numerics` (the control-theory pieces only those examples use: the
seed's plants, Riccati and LQG/LTR designs, output feedback, the DF-MRAC bounds),
`airstar_readings` and `damage_readings` (the seed's AirSTAR and damage findings under each
reading of its text), `seed_channels` (experiments with the seed's Section 4.7 channel set),
`airstar_cards` (the AirSTAR cards' study over law settings), `identification_seeds` (the
undamaged OMS card over turbulence seeds: the scatter of one maneuver's margins).

The product (cards, flight, link, results, campaigns) reads without this package; the laws a
card can fly stay in `controllers`.

May import: every layer below (`campaigns`, `results`, `flight`, ..., `core`) and
`controllers`.
"""
