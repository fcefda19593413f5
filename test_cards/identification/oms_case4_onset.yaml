# yaml-language-server: $schema=../card.schema.json
# Margins while the law adapts (issue 35; docs/guide/flight-test-identification.md, "Margins
# through a fault onset"): read with `harness identify RUN --sliding`.
id: oms-case4-onset
title: "OMS at the plant input through the onset of case 4's C_m_alpha -50 % and C_l_p +0.2"
objective: >
  Track the margins of the loop broken at the plant input over a sliding window of whole OMS
  periods while case 4's aerodynamic change switches on mid-maneuver, for the baseline, DF-MRAC
  and DF-MRAC + ALR: does the adaptive law keep its margin after the fault, and how fast does
  the estimate move?
source: "Grauer, NTRS 20160007738 (margins over a sliding window through a fault); Yucelen (2012), Section 4.8.3"
notes: >
  Nine windows of 10 s from 1 s (as oms_case4.yaml: 0.2-3 Hz interleaved across the three
  axes, 1 deg of surface per axis, light turbulence). The change switches on at 41 s, the
  start of the fifth window, so the sliding windows of whole periods either end before it or
  start after it, or straddle it. Case 4's changes in the aero model (method: aero), as
  oms_case4.yaml. No pilot inputs.
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers:
  - {name: baseline, law: baseline}
  - {name: dfmrac, law: dfmrac}
  - {name: adaptive, law: dfmrac_alr}
duration_s: 92
excitation: {kind: oms, channels: [roll, pitch, yaw], amplitude_deg: 1.0, window_s: 10.0,
             windows: 9, start_s: 1.0, band_hz: [0.2, 3.0]}
faults:
  - {kind: cm_alpha, start_s: 41.0, fraction: -0.5, method: aero}
  - {kind: cl_p, start_s: 41.0, increment: 0.2, method: aero}
environment:
  seed: 3504
  turbulence: {intensity: light, model: jsbsim}
limits:
  bank_deg: 60
  alpha_deg: {min: -4, max: 12}
  alt_ft: {min: 400, max: 2000}
pass_criteria:
  - expr: "baseline.verdict == 'completed'"
    why: "the maneuver must be flown to the end to be analysed"
