"""Frequency-domain equation-error estimates of the rows of a linear model dx/dt = A x + B u.

Morelli, "Real-Time Parameter Estimation in the Frequency Domain", AIAA 99-4043 (J. Guid.
Control Dyn. 23(5), 2000), and Klein and Morelli, "Aircraft System Identification", AIAA 2006,
Ch. 7 (equation error in the frequency domain): one row, e.g. q_dot = M_alpha alpha + M_q q +
M_de de, is in Fourier transforms at each excited w_k

    Z(w_k) = sum_j theta_j X_j(w_k) + residual,   Z = F[dx_i/dt],

with F the finite Fourier transform of `frequency_response.fourier_at`. The least-squares
estimate is theta = [Re(X^H X)]^-1 Re(X^H Z) (Morelli 1999 / Klein and Morelli Ch. 7), i.e.
ordinary least squares on the real stacking [Re X; Im X] theta = [Re Z; Im Z]. Its covariance
is s^2 [Re(X^H X)]^-1 with s^2 = |Z - X theta|^2 / (2K - p) the residual variance of one real
component (2K real equations, p parameters; the usual OLS estimate, Klein and Morelli Ch. 5).
Constant trim values and biases do not enter: every excited w_k >= 2 (2 pi / T) is a whole
harmonic of the window, where a constant transforms to zero.

The transform of the derivative: the measured derivative's own transform if given (e.g. an
angular acceleration), else F[dx/dt] = j w X(w) + x(t_end) - x(0) (integration by parts with
e^{-j w t_end} = 1 at a harmonic; zero for a periodic record). With the j w form the
transforms of the samples must stand for those of the continuous signals: true of the smooth
states (their aliases are filtered by the dynamics) but not of an input that is held between
frames, whose continuous transform is H(w) U(w) with H = sinc(w dt/2) e^{-j w dt/2} for a
zero-order hold (a command held over its frame) and H = sinc^2(w dt/2) for a first-order hold
(linear interpolation between frames, as python-control's `forced_response` assumes); see
Pintelon and Schoukens 2012 on the inter-sample behaviour of the excitation. `input_hold`
applies that H to the input regressors; without it the estimates carry a bias of order
(w dt)^2 (a few 0.1 % at w dt = 0.2), and with a zero-order hold a half-frame delay.

Errors in the regressors (on an aircraft in turbulence, the measured body rates differ from
the air-relative rates the aero model damps) that correlate with the equation's error bias
least squares. `instrumental_row` replaces X^H by W^H, W instruments that correlate with the
regressors but not with those errors (for example a model's response to the exogenous
excitation alone).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from controllers.identification.errors import IdentificationInputError
from controllers.identification.frequency_response import as_frames, fourier_at, whole_windows

HOLDS = ("none", "zoh", "foh")
ESTIMATORS = ("iv", "ols")  # instrumental variables (`instrumental_row`), least squares


def hold_response(w: np.ndarray, dt_s: float, hold: str) -> np.ndarray:
    """H(w) of the inter-frame input hold: 1, sinc(w dt/2) e^{-j w dt/2} or sinc^2(w dt/2)."""
    x = np.sinc(w * dt_s / (2.0 * np.pi))      # numpy's sinc(x) = sin(pi x) / (pi x)
    if hold == "zoh":
        return x * np.exp(-0.5j * w * dt_s)
    if hold == "foh":
        return (x * x).astype(complex)
    if hold == "none":
        return np.ones_like(w, dtype=complex)
    raise IdentificationInputError(f"input hold must be one of {list(HOLDS)}, not {hold!r}")


@dataclass(frozen=True)
class RowEstimate:
    """Estimates of one model row: parameters `names` (p,), their `estimates` and
    `standard_errors` (p,), in the row's own units (e.g. 1/s^2 for M_alpha on q_dot in rad/s^2,
    alpha in rad); `covariance` (p, p); `residual_variance` s^2 of one real component of the
    transformed equation; `fit` = 1 - |residual|^2 / |Z|^2."""

    regressand: str
    names: tuple[str, ...]
    estimates: np.ndarray
    standard_errors: np.ndarray
    covariance: np.ndarray
    residual_variance: float
    fit: float
    frequencies_rad_s: np.ndarray

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """{parameter name: (estimate, standard error)}."""
        return {n: (float(e), float(s))
                for n, e, s in zip(self.names, self.estimates, self.standard_errors, strict=True)}


def least_squares_row(regressand: np.ndarray, regressors: np.ndarray, names: Sequence[str],
                      regressand_name: str, frequencies_rad_s: np.ndarray) -> RowEstimate:
    """Equation-error estimate of Z (K,) on X (K, p), complex transforms at K frequencies."""
    z, x = _row_arrays(regressand, regressors, names, regressand_name)
    return _solve_row(z, x, None, names, regressand_name, frequencies_rad_s,
                      f"regressors {list(names)} are collinear at the excited frequencies")


def instrumental_row(regressand: np.ndarray, regressors: np.ndarray, instruments: np.ndarray,
                     names: Sequence[str], regressand_name: str, frequencies_rad_s: np.ndarray
                     ) -> RowEstimate:
    """Instrumental-variable estimate of Z (K,) on X (K, p) with instruments W (K, p), complex
    transforms at K frequencies: theta = [Re(W^H X)]^-1 Re(W^H Z) on the real stacking, with
    covariance s^2 A^-1 Re(W^H W) A^-T, A = Re(W^H X) (Soderstrom and Stoica, "Instrumental
    Variable Methods for System Identification", 1983). Consistent where the regressors carry
    errors correlated with the equation's (least squares is not) as long as W correlates with
    the regressors and not with those errors."""
    z, x = _row_arrays(regressand, regressors, names, regressand_name)
    wi = np.asarray(instruments, dtype=complex)
    if wi.shape != x.shape:
        raise IdentificationInputError(f"row {regressand_name}: instruments of shape "
                                       f"{wi.shape} for regressors of shape {x.shape}")
    if not np.all(np.isfinite(wi)):
        raise IdentificationInputError(f"row {regressand_name}: non-finite instruments")
    return _solve_row(z, x, wi, names, regressand_name, frequencies_rad_s,
                      f"the instruments do not determine {list(names)} at the excited "
                      f"frequencies")


def _row_arrays(regressand: np.ndarray, regressors: np.ndarray, names: Sequence[str],
                regressand_name: str) -> tuple[np.ndarray, np.ndarray]:
    z = np.asarray(regressand, dtype=complex).reshape(-1)
    x = np.asarray(regressors, dtype=complex)
    if x.ndim != 2 or x.shape[0] != z.size or x.shape[1] != len(names):
        raise IdentificationInputError(f"row {regressand_name}: {len(names)} regressors do not "
                                       f"fit the transforms' shape {x.shape}")
    k, p = x.shape
    if 2 * k <= p:
        raise IdentificationInputError(f"row {regressand_name}: {k} frequencies cannot estimate "
                                       f"{p} parameters")
    return z, x


def _solve_row(z: np.ndarray, x: np.ndarray, instruments: np.ndarray | None,
               names: Sequence[str], regressand_name: str, frequencies_rad_s: np.ndarray,
               singular: str) -> RowEstimate:
    """The real-stacked estimate with W = X (least squares, `instruments` None) or W given."""
    k, p = x.shape
    xr = np.vstack((x.real, x.imag))
    wr = xr if instruments is None else np.vstack((instruments.real, instruments.imag))
    zr = np.concatenate((z.real, z.imag))
    a = wr.T @ xr
    if np.linalg.cond(a) > 1e12:
        raise IdentificationInputError(f"row {regressand_name}: {singular}")
    theta = np.linalg.solve(a, wr.T @ zr)
    residual = zr - xr @ theta
    s2 = float(residual @ residual / (2 * k - p))
    a_inv = np.linalg.inv(a)
    cov = s2 * a_inv if instruments is None else s2 * a_inv @ (wr.T @ wr) @ a_inv.T
    fit = float(1.0 - (residual @ residual) / max(zr @ zr, 1e-300))
    return RowEstimate(regressand_name, tuple(names), theta, np.sqrt(np.diag(cov)), cov, s2, fit,
                       np.asarray(frequencies_rad_s, dtype=float))


def estimate_rows(states: np.ndarray, inputs: np.ndarray, dt_s: float, window_frames: int,
                  harmonics: Sequence[int], rows: Mapping[str, Sequence[str]],
                  state_names: Sequence[str], input_names: Sequence[str],
                  derivatives: np.ndarray | None = None, input_hold: str = "none",
                  instruments: Mapping[str, np.ndarray] | None = None
                  ) -> dict[str, RowEstimate]:
    """Equation-error estimates of model rows from a record starting at a window's first frame.

    states (frames, ns) and inputs (frames, ni) in SI (rad, rad/s); harmonics: the excited k
    (w = 2 pi k / T) to use, e.g. the union of every OMS channel's; rows: {state name: the state
    and input names regressed on}, e.g. {"q": ("alpha", "q", "de")}; derivatives (frames, ns):
    measured time derivatives of the states, else j w X + x(t_end) - x(0) is used (x(t_end)
    is the frame after the whole windows if the record holds it, else x(0): periodic), with
    the input regressors multiplied by the `input_hold` response ("none", "zoh", "foh"; used
    only with the j w form: a measured derivative is a sample like the inputs).
    `instruments` ({regressor name: (K,) complex} at the harmonics, in their order): the rows
    by instrumental variables (`instrumental_row`) instead of least squares."""
    x = as_frames(states, "the states")
    u = as_frames(inputs, "the inputs")
    if x.shape[0] != u.shape[0] or x.shape[1] != len(state_names) or u.shape[1] != len(
            input_names):
        raise IdentificationInputError(f"states {x.shape} and inputs {u.shape} do not match "
                                       f"{len(state_names)} state and {len(input_names)} input "
                                       f"names over the same frames")
    length = whole_windows(x.shape[0], window_frames) * window_frames
    windows = length // window_frames
    ks = np.unique(np.asarray(harmonics, dtype=int))
    if ks.size == 0 or ks[0] < 2 or 2 * ks[-1] >= window_frames:
        raise IdentificationInputError("equation error needs harmonics with 2 <= k < N/2")
    bins = ks * windows
    w = 2.0 * np.pi * ks / (window_frames * dt_s)
    xf = fourier_at(x, dt_s, bins, length)
    uf = fourier_at(u, dt_s, bins, length)
    hold = hold_response(w, dt_s, input_hold)
    if derivatives is not None:
        dx = as_frames(derivatives, "the state derivatives")
        if dx.shape != x.shape:
            raise IdentificationInputError(f"state derivatives {dx.shape} do not match the "
                                           f"states {x.shape}")
        dxf = fourier_at(dx, dt_s, bins, length)
    else:
        end = x[length] if x.shape[0] > length else x[0]
        dxf = 1j * w[:, None] * xf + (end - x[0])[None, :]
        uf = uf * hold[:, None]
    columns = dict(zip(state_names, xf.T, strict=True)) | dict(zip(input_names, uf.T,
                                                                   strict=True))
    out = {}
    for target, regressors in rows.items():
        if target not in state_names:
            raise IdentificationInputError(f"row {target!r} is not one of the states "
                                           f"{list(state_names)}")
        unknown = [r for r in regressors if r not in columns]
        if unknown or len(set(regressors)) != len(regressors):
            raise IdentificationInputError(f"row {target!r}: regressors {list(regressors)} must "
                                           f"be distinct states or inputs")
        z = dxf[:, list(state_names).index(target)]
        x_row = np.column_stack([columns[r] for r in regressors])
        if instruments is None:
            out[target] = least_squares_row(z, x_row, tuple(regressors), target, w)
            continue
        missing = [r for r in regressors if r not in instruments]
        if missing:
            raise IdentificationInputError(f"row {target!r}: no instrument for {missing}")
        out[target] = instrumental_row(z, x_row, np.column_stack(
            [np.asarray(instruments[r], dtype=complex).reshape(-1) for r in regressors]),
            tuple(regressors), target, w)
    return out
