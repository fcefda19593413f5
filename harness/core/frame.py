"""The frame period of the loop: AirSTAR's telemetry and control frame, 200 Hz.

Plain data, below everything that uses it: the sim is generated for it
(`harness.aircraft.sim`), a card's law gains are checked at it (`harness.cards.card`).
"""

FRAME_DT = 1.0 / 200.0  # s
