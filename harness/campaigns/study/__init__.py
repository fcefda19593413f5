"""Trade studies: a grid over law parameters flown over cards, with the flown delay margin.

A study is (cards, grid, reference controller, optional delay-margin card and sweep
settings). Grid point i gives each varied controller its parameters (`Vary`): a field of its
law's `gains` (``adaptive.kappa_m``) or ``CONTROLLER.learning_rate_scale``, one factor c on
the gain set's Gamma_kappa2, kappa_12 and kappa_22 together (the knob of
`controllers.analysis.flight_gain_set`; 1 = the gain set, or the card's own overrides of
those gains, as they are). Every point's cards are then ordinary cards with explicit
`gains`, flown as `harness run` and `harness sweep` fly them (`point_card`).

Tasks are one flight of a (card, controller) or one delay-margin bisection of a controller,
each named by the SHA-256 of what determines it (model files, card file, the controller's
law, gain set and gains, the sweep settings), so a controller that is not varied (the
baseline) is flown once per card, not once per point, and re-running a study (or a larger
grid into the same folder) flies only what is missing. Results are stored as they land in
DIR/runs/<key>.json (`harness.campaigns.campaign.CampaignStore`, written atomically).

Modules: `grid` (the `--vary` options, the grid within its caps, the checks of names and
values, and each point's cards), `tasks` (the tasks of a study, their keys, flying them on a
Dask client), `reports` (per point the results assembled, the study's JSON, table, plot and
HTML report).
"""
