"""Orthogonal phase-optimized multisine (OMS) inputs.

Morelli, "Multiple input design for real-time parameter estimation in the frequency domain",
IFAC SYSID 2003 (and AIAA 99-4043): channel j is u_j(t) = sum_{k in K_j} a_j sin(w_k t + phi_k),
w_k = 2 pi k / T, the harmonics k of 1/T over the window T dealt out in turn to the channels
(interleaved, so every channel spans the band), lowest k >= 2 and w_k below Nyquist. Distinct
harmonics of 1/T are orthogonal over T, in continuous time and over the N = T / dt samples of
one window (sum_n sin(2 pi k n/N + a) sin(2 pi l n/N + b) = 0 for k != l, k + l < N), so each
channel's response can be told apart in one maneuver. Phases: Schroeder's (Schroeder, IEEE
Trans. Inf. Theory 16(1), 1970, eq 11 with equal powers) as the start, then a lower relative
peak factor RPF = (max u - min u) / (2 sqrt(2) rms u) (Morelli 2003; 1 for one sinusoid) by
the time-frequency swapping (iterative clipping) algorithm of Van der Ouderaa, Schoukens and
Renneboog (IEEE Trans. Instrum. Meas. 37(1), 1988), keeping each component's amplitude, then a
quasi-Newton descent of the L_p norm of u for p = 8 ... 128 (a smooth approximation of the
peak: Guillaume, Schoukens, Pintelon and Kollar, IEEE Trans. Instrum. Meas. 40(6), 1991); last,
Morelli's time shift of each channel's origin to a zero crossing of its signal, so it starts
and ends (t = T, by periodicity) at zero, which changes neither the spectrum's amplitudes nor
the orthogonality.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.identification.errors import IdentificationInputError

CLIP_ITERATIONS = 200   # swapping iterations per channel
CLIP_LEVEL = 0.9        # clip at this fraction of the current peak |u| each iteration
LP_NORMS = (8, 16, 32, 64, 128)  # even p of the L_p-norm descent, in turn
LP_ITERATIONS = 60      # BFGS iterations for each p


@dataclass(frozen=True)
class MultisineDesign:
    """An OMS input: `signals` (windows * window_frames + 1, channels), frame 0 at t = 0, the
    last frame the closing zero at t = windows * T. Amplitudes in the caller's unit (e.g. rad of
    surface); frequencies rad/s."""

    dt_s: float
    window_frames: int
    windows: int
    harmonics: tuple[tuple[int, ...], ...]      # per channel: k of w_k = 2 pi k / T
    amplitudes: np.ndarray                      # (channels,) peak |u_j|
    component_amplitudes: np.ndarray            # (channels,) a_j of each sinusoid of channel j
    phases_rad: tuple[np.ndarray, ...]          # per channel, at t = 0 (after the zero shift)
    relative_peak_factors: np.ndarray           # (channels,) achieved RPF over one window
    schroeder_peak_factors: np.ndarray          # (channels,) RPF of the Schroeder start
    signals: np.ndarray

    @property
    def window_s(self) -> float:
        return self.window_frames * self.dt_s

    @property
    def channels(self) -> int:
        return len(self.harmonics)

    @property
    def frequencies_rad_s(self) -> tuple[np.ndarray, ...]:
        """Per channel, the excited frequencies 2 pi k / T (rad/s)."""
        return tuple(2.0 * np.pi * np.asarray(k, dtype=float) / self.window_s
                     for k in self.harmonics)


def relative_peak_factor(u: np.ndarray) -> float:
    """RPF = (max u - min u) / (2 sqrt(2) rms u) of a 1-D signal (Morelli 2003)."""
    u = np.asarray(u, dtype=float)
    return float((u.max() - u.min()) / (2.0 * np.sqrt(2.0) * np.sqrt(np.mean(u * u))))


def window_frames_of(window_s: float, dt_s: float) -> int:
    """Frames N = T / dt of a window, which must be a whole number."""
    for name, value in (("window", window_s), ("frame time", dt_s)):
        if not (np.isfinite(value) and value > 0.0):
            raise IdentificationInputError(f"OMS {name} must be a positive finite number of "
                                           f"seconds, not {value!r}")
    n = int(round(window_s / dt_s))
    if n < 8 or abs(n * dt_s - window_s) > 1e-9 * window_s:
        raise IdentificationInputError(f"OMS window {window_s} s must be a whole number (>= 8) "
                                       f"of {dt_s} s frames")
    return n


def interleaved_harmonics(window_s: float, dt_s: float, channels: int,
                          band_hz: tuple[float, float], null_every: int = 0
                          ) -> tuple[tuple[int, ...], ...]:
    """Harmonics k (f = k / T Hz) in the band dealt out in turn to the channels: channel j gets
    the j-th, (j + channels)-th, ... (Morelli 2003). Band: 2 / T <= low <= high < Nyquist.
    null_every > 0 leaves every null_every-th harmonic of the band unexcited (a frequency to
    measure the noise at within one window)."""
    n = window_frames_of(window_s, dt_s)
    if not (isinstance(channels, int | np.integer) and channels >= 1):
        raise IdentificationInputError(f"OMS needs at least one channel, not {channels!r}")
    try:
        low, high = (float(f) for f in band_hz)
    except (TypeError, ValueError):
        raise IdentificationInputError(f"OMS band must be two frequencies in Hz, not "
                                       f"{band_hz!r}") from None
    nyquist = 0.5 / dt_s
    if not (np.isfinite(low) and np.isfinite(high) and low <= high):
        raise IdentificationInputError(f"OMS band must be finite with low <= high, not "
                                       f"({low}, {high}) Hz")
    if low < 2.0 / window_s * (1.0 - 1e-9):
        raise IdentificationInputError(f"OMS band's low frequency {low} Hz is below 2/T = "
                                       f"{2.0 / window_s:g} Hz of the {window_s} s window")
    if high >= nyquist:
        raise IdentificationInputError(f"OMS band's high frequency {high} Hz is not below the "
                                       f"Nyquist frequency {nyquist:g} Hz")
    ks = np.arange(int(np.ceil(low * window_s - 1e-9)), int(np.floor(high * window_s + 1e-9)) + 1)
    ks = ks[ks < (n + 1) // 2]                  # strictly below Nyquist in samples
    if isinstance(null_every, bool) or not isinstance(null_every, int | np.integer) or (
            null_every < 0 or null_every == 1):
        raise IdentificationInputError(f"OMS null_every must be 0 or a whole number >= 2, not "
                                       f"{null_every!r}")
    if null_every:
        ks = ks[np.arange(ks.size) % null_every != null_every - 1]
    if len(ks) < channels:
        raise IdentificationInputError(f"OMS band ({low}, {high}) Hz holds {len(ks)} harmonics "
                                       f"of 1/T = {1.0 / window_s:g} Hz, fewer than the "
                                       f"{channels} channels")
    return tuple(tuple(int(k) for k in ks[j::channels]) for j in range(channels))


def check_harmonics(harmonics: Sequence[Sequence[int]], window_frames: int, window_s: float
                    ) -> tuple[tuple[int, ...], ...]:
    """Validated per-channel harmonic sets: integers, 2 <= k < N/2, none shared by channels."""
    sets: list[tuple[int, ...]] = []
    seen: dict[int, int] = {}
    for j, ks in enumerate(harmonics):
        row = []
        for k in ks:
            if isinstance(k, bool) or not float(k).is_integer():
                raise IdentificationInputError(f"OMS channel {j}: harmonic {k!r} is not an "
                                               f"integer multiple of 1/T")
            k = int(k)
            if k < 2:
                raise IdentificationInputError(f"OMS channel {j}: {k / window_s:g} Hz is below "
                                               f"2/T = {2.0 / window_s:g} Hz")
            if 2 * k >= window_frames:
                raise IdentificationInputError(f"OMS channel {j}: {k / window_s:g} Hz is not "
                                               f"below the Nyquist frequency "
                                               f"{window_frames / (2.0 * window_s):g} Hz")
            if k in seen:
                raise IdentificationInputError(f"OMS channels {seen[k]} and {j} share "
                                               f"{k / window_s:g} Hz; channel sets must not "
                                               f"overlap")
            seen[k] = j
            row.append(k)
        if not row:
            raise IdentificationInputError(f"OMS channel {j} has no frequency")
        sets.append(tuple(sorted(row)))
    if not sets:
        raise IdentificationInputError("OMS needs at least one channel")
    return tuple(sets)


def schroeder_phases(count: int) -> np.ndarray:
    """phi_k = -pi k (k - 1) / M, k = 1..M: Schroeder (1970) eq 11 for M equal powers."""
    k = np.arange(1, count + 1, dtype=float)
    return np.mod(-np.pi * k * (k - 1.0) / count, 2.0 * np.pi)


def _synthesize(ks: np.ndarray, phases: np.ndarray, n: int) -> np.ndarray:
    """sum_k sin(2 pi k m / n + phi_k), m = 0..n-1, by the inverse real DFT (unit amplitudes)."""
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[ks] = n / 2j * np.exp(1j * phases)   # a sin(x + phi) = Im(a e^{j(x + phi)})
    return np.fft.irfft(spectrum, n=n)


def _swap_phases(ks: np.ndarray, phases: np.ndarray, n: int, iterations: int) -> np.ndarray:
    """Van der Ouderaa et al. (1988): clip the signal, keep the phases of the clipped signal's
    DFT at the excited harmonics with the amplitudes restored; the lowest-RPF phases seen."""
    best, best_rpf = phases, relative_peak_factor(_synthesize(ks, phases, n))
    for _ in range(iterations):
        u = _synthesize(ks, phases, n)
        level = CLIP_LEVEL * np.max(np.abs(u))
        phases = np.angle(np.fft.rfft(np.clip(u, -level, level))[ks]) + np.pi / 2.0
        rpf = relative_peak_factor(_synthesize(ks, phases, n))
        if rpf < best_rpf:
            best, best_rpf = phases, rpf
    return np.mod(best, 2.0 * np.pi)


def _lp_descent(ks: np.ndarray, phases: np.ndarray, n: int) -> np.ndarray:
    """Phases lowering ||u||_p, p in LP_NORMS in turn (Guillaume et al. 1991), by BFGS with the
    gradient d/dphi_k (1/p) ln sum_m u_m^p = sum_m (u_m/c)^(p-1) cos(x_mk + phi_k) / (c s),
    s = sum_m (u_m/c)^p, c = max |u| (the scaling keeps u^p finite); the sum over m is
    Re(e^{j phi_k} conj(W_k)), W the DFT of (u/c)^(p-1)."""

    def cost(phi: np.ndarray, p: int) -> tuple[float, np.ndarray]:
        u = _synthesize(ks, phi, n)
        c = np.max(np.abs(u))
        r = u / c
        s = np.sum(r ** p)
        grad = np.real(np.exp(1j * phi) * np.conj(np.fft.rfft(r ** (p - 1))[ks])) / (c * s)
        return float(np.log(c) + np.log(s) / p), grad

    from scipy.optimize import minimize  # here: loading a card needs no optimizer

    for p in LP_NORMS:
        phases = minimize(cost, phases, args=(p,), jac=True, method="BFGS",
                          options={"maxiter": LP_ITERATIONS}).x
    return np.mod(phases, 2.0 * np.pi)


def _zero_start(ks: np.ndarray, phases: np.ndarray, n: int) -> np.ndarray:
    """Phases shifted to the zero crossing of u(t) with the smallest slope (Morelli 2003: move
    the time origin to a zero crossing), found on the samples and refined on the continuous
    signal u(x) = sum sin(k x + phi), x = 2 pi t / T."""
    from scipy.optimize import brentq

    kf = ks.astype(float)

    def u(x: float) -> float:
        return float(np.sum(np.sin(kf * x + phases)))

    fine = 8 * n
    xs = 2.0 * np.pi * np.arange(fine + 1) / fine
    values = np.sin(np.outer(xs, kf) + phases).sum(axis=1)
    idx = np.nonzero(np.signbit(values[:-1]) != np.signbit(values[1:]))[0]
    roots = [brentq(u, xs[i], xs[i + 1], xtol=1e-15) if values[i] != 0.0 else xs[i] for i in idx]
    slopes = [abs(float(np.sum(kf * np.cos(kf * x + phases)))) for x in roots]
    x0 = roots[int(np.argmin(slopes))]
    return np.mod(phases + kf * x0, 2.0 * np.pi)


def design_oms(window_s: float, dt_s: float, amplitudes: Sequence[float],
               band_hz: tuple[float, float] | None = None, windows: int = 1,
               harmonics: Sequence[Sequence[int]] | None = None,
               null_every: int = 0, iterations: int = CLIP_ITERATIONS) -> MultisineDesign:
    """OMS input over `windows` repeats of a window of `window_s` seconds at `dt_s` frames.

    amplitudes: peak |u_j| per channel (> 0, the caller's unit); band_hz: (low, high) Hz whose
    harmonics of 1/T are interleaved across the channels (`null_every`: see
    `interleaved_harmonics`), or `harmonics`: explicit per-channel sets of k (f = k / T).
    Raises IdentificationInputError (one line) on a bad design."""
    n = window_frames_of(window_s, dt_s)
    amps = np.asarray(amplitudes, dtype=float).reshape(-1)
    if amps.size == 0 or not np.all(np.isfinite(amps)) or np.any(amps <= 0.0):
        raise IdentificationInputError(f"OMS amplitudes must be positive and finite, one per "
                                       f"channel, not {list(np.asarray(amplitudes).ravel())}")
    if isinstance(windows, bool) or not isinstance(windows, int | np.integer) or windows < 1:
        raise IdentificationInputError(f"OMS windows must be a whole number >= 1, not "
                                       f"{windows!r}")
    if (band_hz is None) == (harmonics is None):
        raise IdentificationInputError("OMS needs either a band or explicit harmonics, not "
                                       "both or neither")
    if harmonics is None:
        sets = interleaved_harmonics(window_s, dt_s, amps.size, band_hz, null_every)
    else:
        sets = check_harmonics(harmonics, n, window_s)
    if len(sets) != amps.size:
        raise IdentificationInputError(f"OMS has {len(sets)} channel frequency sets but "
                                       f"{amps.size} amplitudes")
    phases, rpfs, starts, scales = [], [], [], []
    columns = []
    for j, ks in enumerate(sets):
        karr = np.asarray(ks)
        start = schroeder_phases(len(ks))
        starts.append(relative_peak_factor(_synthesize(karr, start, n)))
        swapped = _swap_phases(karr, start, n, iterations)
        polished = _lp_descent(karr, swapped, n)
        phi = min((swapped, polished),
                  key=lambda ph: relative_peak_factor(_synthesize(karr, ph, n)))
        phi = _zero_start(karr, phi, n)
        unit = _synthesize(karr, phi, n)
        scale = amps[j] / np.max(np.abs(unit))
        phases.append(phi)
        scales.append(scale)
        rpfs.append(relative_peak_factor(unit))
        columns.append(np.concatenate((np.tile(scale * unit, windows), [0.0])))
    return MultisineDesign(float(dt_s), n, int(windows), sets, amps.copy(), np.asarray(scales),
                           tuple(phases), np.asarray(rpfs), np.asarray(starts),
                           np.column_stack(columns))
