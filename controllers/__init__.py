"""Control laws and their design: pure numerics (numpy/scipy), no I/O, no JSBSim, no MAVLink.

- `design`: AirSTAR design data (LQR-PI baseline, allocation, reference model, P, margins).
- `law`: the control-law contract and `make_law(name, design)`.
- `baseline`, `adaptive`: the baseline, DF-MRAC (+ALR, eqs 151-155) and MRAC (eq 7) laws.
- `dfmrac`, `mrac`, `basis`, `delay`, `margins`: generic cores usable on any (A, B, basis).
- `reference_model`: the reference model's frame (eq 4, exact for a held command).
- `identification`: flight-test identification from OMS inputs (responses, margins, derivatives).
"""
