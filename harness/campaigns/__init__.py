"""Campaigns: many flights of cards - Monte Carlo, delay-margin sweeps, trade studies, benchmarks.

`campaign` (Monte Carlo on Dask), `delay_margin` (bisection on an added input latency),
`study` (a grid over law parameters: `study.grid`, `study.tasks`, `study.reports`),
`bench` (frames/s of the loop's parts).

May import: every layer below (`results`, `flight`, `link`, `cards`, `aircraft`, `core`).
"""
