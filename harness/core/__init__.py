"""Core: what every layer uses and that knows nothing of aircraft, cards or flight.

`errors` (one-line user errors, exit codes), `paths` (where the model and NASA's data live),
`jsonio` (the one JSON encoder), `inputfiles` (bounded reading of the files a user gives),
`signing_key` (MAVLink signing key files), `files` (atomic writes), `interrupt`
(SIGINT/SIGTERM as a flag), `progress` (tqdm bars), `columns` (the recorded columns and their
Parquet writer), `frame` (the 200 Hz frame period), `streams` (a card's seeded random
streams), `threads` (one thread per native pool: one worker, one core), `native` (loading
the optional C fast paths), `by_content` (values remembered by their data's pickle).

May import: the standard library and third-party packages only (no other `harness` package,
no `controllers`).
"""
