"""Frequency responses at the excited frequencies of an OMS input, with coherence and noise.

Fourier transform: the finite Fourier transform X(w) = dt sum_m x_m e^{-j w m dt} over whole
windows (Morelli, AIAA 99-4043), a DFT of the whole record at exactly w_k = 2 pi k / T: no
window function, and no leakage from a periodic input whose harmonics are those of the window
(Pintelon and Schoukens, "System Identification: A Frequency Domain Approach", 2nd ed. 2012,
Ch. 2, periodic excitations).

Response from the injected (noise-free) signal r_i of channel i to a recorded signal z, at
channel i's own harmonics: G_zi(w_k) = Z(w_k) / R_i(w_k) (orthogonal channels: R_j(w_k) = 0 for
j != i, so Z(w_k) holds channel i's contribution alone). Noise: sigma_Z^2(w_k), the mean |Z|^2
at the NOISE_BINS nearest bins of the record that no channel excites (Pintelon and Schoukens
Ch. 2, the noise from the non-excited lines). Standard deviation of G (complex, radial:
sigma_G^2 = E|G^ - G|^2): sigma_G = sigma_Z / |R_i|. Coherence: gamma^2 = 1 - sigma_Z^2 / |Z|^2
(clipped to [0, 1]), the coherent part of the output power (Bendat and Piersol, "Random Data",
4th ed. 2010, Ch. 6, the coherent output spectrum: gamma^2 = G_vv / G_yy). To first order
sigma_G = |G| sqrt(1 - gamma^2) / gamma: the coherence form of the random error of a frequency
response (Bendat and Piersol Ch. 9), whose magnitude and phase (rad) parts each carry
sigma_G / (sqrt(2) |G|).

MIMO: the full matrix at the union of all channels' harmonics, each column measured at its own
channel's harmonics and interpolated across its neighbours at the others' (linear in frequency
in log-amplitude and unwrapped phase, extrapolated at the ends), the interleaved-frequency
method of UMN OpenFlightAnalysis (Core/FreqTrans.py, FreqRespFuncEst with InterpPolar) and
Grauer and Boucher ("Aircraft System Identification from Multisine Inputs and Frequency
Responses", 2020).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np

from controllers.identification.errors import IdentificationInputError

NOISE_BINS = 4   # non-excited bins averaged for the noise at each excited bin


@dataclass(frozen=True)
class ResponseEstimate:
    """Identified responses at the excited frequencies (K,) rad/s: `response`, `std` (complex
    radial standard deviation) and `coherence`, each (K, outputs, inputs); `measured` (K, inputs)
    is True where column i is measured (channel i's own harmonic), False where interpolated."""

    frequencies_rad_s: np.ndarray
    response: np.ndarray
    std: np.ndarray
    coherence: np.ndarray
    measured: np.ndarray
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    def frd(self) -> control.FrequencyResponseData:
        """The response as python-control FrequencyResponseData (outputs x inputs)."""
        return control.frd(np.transpose(self.response, (1, 2, 0)), self.frequencies_rad_s,
                           inputs=list(self.input_names), outputs=list(self.output_names))


def as_frames(x: np.ndarray, name: str) -> np.ndarray:
    """A finite (frames, channels) float array (a 1-D signal becomes one channel)."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] == 0:
        raise IdentificationInputError(f"{name} must be a (frames, channels) array, not shape "
                                       f"{np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise IdentificationInputError(f"{name} has non-finite samples")
    return a


def whole_windows(frames: int, window_frames: int) -> int:
    """Number of whole windows in a record (>= 1)."""
    if window_frames < 8 or frames < window_frames:
        raise IdentificationInputError(f"the record of {frames} frames is shorter than one "
                                       f"{window_frames}-frame window")
    return frames // window_frames


def fourier_at(x: np.ndarray, dt_s: float, bins: np.ndarray, length: int) -> np.ndarray:
    """Finite Fourier transform dt sum_{m < length} x_m e^{-j 2 pi b m / length} at the whole
    bins b (< length / 2) of the first `length` frames of x (frames, n): (len(bins), n). The
    bins are the record's own DFT lines, so the FFT gives them exactly."""
    return dt_s * np.fft.rfft(x[:length], axis=0)[np.asarray(bins, dtype=int)]


def noise_bins(excited: np.ndarray, length: int, count: int = NOISE_BINS) -> np.ndarray:
    """For each excited bin, the `count` nearest bins of 1..length/2 - 1 that are not excited
    (ties to the lower bin), each within 2 * count bins of it: (len(excited), count)."""
    candidates = np.setdiff1d(np.arange(1, (length + 1) // 2), excited)
    if candidates.size >= count:
        dist = np.abs(candidates[None, :] - excited[:, None])
        order = np.argsort(2 * dist + (candidates[None, :] > excited[:, None]), axis=1,
                           kind="stable")[:, :count]
        if np.max(np.take_along_axis(dist, order, axis=1)) <= 2 * count:
            return candidates[order]
    raise IdentificationInputError("the record has no unexcited frequencies near the excited "
                                   "ones to estimate the noise from: fly two or more windows or "
                                   "leave harmonics unexcited (null_every)")


def _interp_column(w_own: np.ndarray, values: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Complex values (K_i, n) at w_own interpolated to w in log-amplitude and unwrapped phase,
    linearly, extrapolated linearly beyond the ends (OpenFlightAnalysis InterpPolar)."""
    if w_own.size == 1:
        return np.repeat(values, w.size, axis=0)
    logamp = np.log(np.maximum(np.abs(values), 1e-300))
    phase = np.unwrap(np.angle(values), axis=0)
    out = np.empty((w.size, values.shape[1]), dtype=complex)
    idx = np.clip(np.searchsorted(w_own, w) - 1, 0, w_own.size - 2)
    s = ((w - w_own[idx]) / (w_own[idx + 1] - w_own[idx]))[:, None]
    la = logamp[idx] + s * (logamp[idx + 1] - logamp[idx])
    ph = phase[idx] + s * (phase[idx + 1] - phase[idx])
    out[:] = np.exp(la + 1j * ph)
    return out


def analysis_bins(harmonics: Sequence[Sequence[int]], window_frames: int, windows: int
                  ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """(own harmonics per channel, their sorted union, the noise bins (K, NOISE_BINS)) of a
    record of `windows` whole windows; the excited bins of the record are union * windows."""
    own = [np.asarray(sorted(int(k) for k in ks)) for ks in harmonics]
    union = np.unique(np.concatenate(own))
    if union.size != sum(o.size for o in own) or union[0] < 2 or 2 * union[-1] >= window_frames:
        raise IdentificationInputError("harmonic sets must be disjoint, with 2 <= k < N/2")
    return own, union, noise_bins(union * windows, windows * window_frames)


def estimate_response(injected: np.ndarray, outputs: np.ndarray, dt_s: float,
                      window_frames: int, harmonics: Sequence[Sequence[int]],
                      input_names: Sequence[str] | None = None,
                      output_names: Sequence[str] | None = None) -> ResponseEstimate:
    """Responses from the injected OMS signals (frames, inputs) to recorded outputs (frames,
    outputs), both starting at a window's first frame, over the whole windows they hold;
    `harmonics` per input channel as in `MultisineDesign.harmonics` (k: w = 2 pi k / T)."""
    r = as_frames(injected, "the injected signal")
    z = as_frames(outputs, "the recorded outputs")
    if r.shape[0] != z.shape[0]:
        raise IdentificationInputError(f"the injected signal has {r.shape[0]} frames but the "
                                       f"outputs {z.shape[0]}")
    if len(harmonics) != r.shape[1]:
        raise IdentificationInputError(f"{len(harmonics)} harmonic sets for {r.shape[1]} "
                                       f"injected channels")
    windows = whole_windows(r.shape[0], window_frames)
    length = windows * window_frames
    own, union, nb = analysis_bins(harmonics, window_frames, windows)   # nb: (K, NOISE_BINS)
    bins = union * windows
    zf = fourier_at(z, dt_s, bins, length)                         # (K, outputs)
    rf = fourier_at(r, dt_s, bins, length)                         # (K, inputs)
    zn = fourier_at(z, dt_s, nb.ravel(), length).reshape(*nb.shape, z.shape[1])
    w = 2.0 * np.pi * union / (window_frames * dt_s)
    return response_from_transforms(rf, zf, zn, w, own, union, input_names, output_names)


def response_from_transforms(rf: np.ndarray, zf: np.ndarray, zn: np.ndarray, w: np.ndarray,
                             own: Sequence[np.ndarray], union: np.ndarray,
                             input_names: Sequence[str] | None = None,
                             output_names: Sequence[str] | None = None) -> ResponseEstimate:
    """The responses (module docstring) from the Fourier transforms at the excited lines
    `union` (K,) of the injected signals rf (K, inputs) and the outputs zf (K, outputs), and of
    the outputs at each line's noise bins zn (K, NOISE_BINS, outputs); w (K,) rad/s; `own`:
    each channel's harmonics (`analysis_bins`)."""
    noise_power = np.mean(np.abs(zn) ** 2, axis=1)                 # (K, outputs)
    n_in, n_out = rf.shape[1], zf.shape[1]
    response = np.empty((union.size, n_out, n_in), dtype=complex)
    std = np.empty((union.size, n_out, n_in))
    coherence = np.empty((union.size, n_out, n_in))
    measured = np.zeros((union.size, n_in), dtype=bool)
    for i, ks in enumerate(own):
        rows = np.searchsorted(union, ks)
        measured[rows, i] = True
        ri = rf[rows, i][:, None]
        if np.any(np.abs(ri) <= 1e-12 * np.max(np.abs(rf[rows, i]))):
            raise IdentificationInputError(f"injected channel {i} does not excite all of its "
                                           f"harmonics")
        g = zf[rows] / ri
        s = np.sqrt(noise_power[rows]) / np.abs(ri)
        c = np.clip(1.0 - noise_power[rows] / np.maximum(np.abs(zf[rows]) ** 2, 1e-300), 0, 1)
        response[:, :, i] = _interp_column(w[rows], g, w)
        for col, values in ((std, s), (coherence, c)):
            col[:, :, i] = np.column_stack([np.interp(w, w[rows], v) for v in values.T])
        response[rows, :, i], std[rows, :, i], coherence[rows, :, i] = g, s, c
    names_in = tuple(input_names) if input_names is not None else tuple(
        f"r{i}" for i in range(n_in))
    names_out = tuple(output_names) if output_names is not None else tuple(
        f"z{j}" for j in range(n_out))
    return ResponseEstimate(w, response, std, coherence, measured, names_in, names_out)
