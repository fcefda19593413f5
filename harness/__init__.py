"""Flight-test emulation harness for adaptive flight control on the NASA AirSTAR T2.

The aircraft and range side: JSBSim model wrapper (`sim`), trim and linearization, test
cards, link, ground process, runner, metrics and reports. Control laws live in the separate
`controllers` package (pure numerics), which never imports `harness`.
"""

__version__ = "0.1.0"
