"""Core: what every layer uses and that knows nothing of aircraft, cards or flight.

`errors` (one-line user errors, exit codes), `paths` (where the model and NASA's data live),
`jsonio` (the one JSON encoder), `inputfiles` (bounded reading of the files a user gives),
`files` (atomic writes), `interrupt` (SIGINT/SIGTERM as a flag), `progress` (tqdm bars),
`columns` (the recorded columns and their Parquet writer).

May import: the standard library and third-party packages only (no other `harness` package,
no `controllers`).
"""
