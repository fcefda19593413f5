"""The telemetry/control link between the aircraft and the ground control process.

`mavlink2` (MAVLink 2 framing, byte-identical to pymavlink), `codec` (frames <-> messages,
wire precision), `transport` (UDP, in-memory: bytes only), `impair` (packet loss, duplication,
reordering on a transport), `latency` (sim-time FIFO delay/jitter/loss per direction),
`lockstep` (the frame-by-frame protocol's sans-IO state machines), `lockstep_io` (its
aircraft-side driver over a transport: retransmission, timeouts; the in-process ground),
`tlog`, `telemetry` (ground station view), `gcs` (ground-station endpoints: pymavlink's URL
forms).
"""
