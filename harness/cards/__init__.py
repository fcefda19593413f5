"""Test cards as data: the YAML schema, loading with line-precise errors, and the parts of a card.

`card` (schema and `load_card`), `inputs` (programmed test inputs), `faults` (the fault
schedule), `limits` (knock-it-off limits), `criteria` (pass-criteria expressions, parsed with
`ast`), `dispersions` (Monte Carlo dispersions).

May import: `harness.core`, `harness.aircraft` (names and ranges a card may give), the
`controllers` package's parameter checks. Never the link, flight, results or campaigns.
"""
