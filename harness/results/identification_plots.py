"""Bode and Nyquist plots of identified plant-input loops beside the linear model's prediction.

Arrays in, PNG bytes out: l_i(jw) of each loop broken at the plant input with the others closed
(`controllers.identification.loop_margins.single_loops`), identified at the excited frequencies
(markers, with 1-sigma bars from the response's uncertainty) and predicted by the design's linear
loop (line); and the margins over sliding windows of the OMS against time (`sliding_png`).
Nothing here flies or reads a run (`harness identify` and `harness report` hand the arrays in).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    _pyplot().close(fig)
    return buf.getvalue()


def bode_png(names: Sequence[str], w: np.ndarray, identified: np.ndarray, rel_std: np.ndarray,
             models: Mapping[str, tuple[np.ndarray, np.ndarray]], title: str) -> bytes:
    """Bode plot: identified l_i (K, n) at w (rad/s) with relative 1-sigma `rel_std` (K, n),
    and each model's l_i: {label: (w' (K',) rad/s, l (K', n))}."""
    plt = _pyplot()
    n = len(names)
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 6), squeeze=False, sharex=True)
    for i, name in enumerate(names):
        mag, ph = axes[0, i], axes[1, i]
        g = identified[:, i]
        db = 20 * np.log10(np.abs(g))
        err_db = 20 * np.log10(1 + np.minimum(rel_std[:, i], 0.99))
        mag.errorbar(w, db, yerr=err_db, fmt="o", ms=4, label="identified (1 sigma)")
        ph.errorbar(w, np.degrees(np.angle(g)), yerr=np.degrees(np.minimum(rel_std[:, i], 3.1)),
                    fmt="o", ms=4)
        for (label, (w_model, model)), style in zip(models.items(), ("-", "--"), strict=False):
            mag.semilogx(w_model, 20 * np.log10(np.abs(model[:, i])), style, label=label)
            ph.semilogx(w_model, np.degrees(np.angle(model[:, i])), style)
        mag.axhline(0.0, color="0.6", lw=0.8)
        ph.axhline(-180.0, color="0.6", lw=0.8)
        ph.axhline(180.0, color="0.6", lw=0.8)
        mag.set_title(f"loop {name} (others closed)")
        mag.set_xscale("log")
        mag.set_ylabel("|l| (dB)")
        ph.set_ylabel("arg l (deg)")
        ph.set_xlabel("frequency (rad/s)")
        mag.grid(True, which="both", alpha=0.3)
        ph.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)


def nyquist_png(names: Sequence[str], identified: np.ndarray,
                models: Mapping[str, np.ndarray], title: str) -> bytes:
    """Nyquist plot of each loop: identified points, each model's curve ({label: l (K', n)}),
    the unit circle and -1."""
    plt = _pyplot()
    n = len(names)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.2), squeeze=False)
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 200))
    for i, name in enumerate(names):
        ax = axes[0, i]
        ax.plot(circle.real, circle.imag, color="0.7", lw=0.8)
        ax.plot([-1], [0], "r+", ms=12)
        for (label, model), style in zip(models.items(), ("-", "--"), strict=False):
            ax.plot(model[:, i].real, model[:, i].imag, style, label=label)
        ax.plot(identified[:, i].real, identified[:, i].imag, "o", ms=4, label="identified")
        ax.set_xlim(-3, 2)
        ax.set_ylim(-2.5, 2.5)
        ax.set_aspect("equal")
        ax.set_title(f"loop {name}")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)


def sliding_png(series: Mapping[str, Mapping[str, np.ndarray]], window_text: str,
                onsets: Sequence[tuple[float, str]], linear: Mapping[str, Mapping[str, float]],
                title: str) -> bytes:
    """Margins over sliding windows against time: the common delay margin (s, top) and the
    balanced disk margin alpha (bottom) of each run in `series` ({label: {'t_s', 'delay_s',
    'delay_std_s', 'alpha', 'alpha_std', 'changed'}} and optionally 'model_delay_s',
    'model_alpha', the identified model's, arrays over the windows, NaN where a window has no
    value; 'changed' True where the faults changed inside the window, drawn as open markers),
    each with its 1-sigma band; `onsets` (sim time s, what switched) as vertical
    lines, `linear` ({label: {'delay_s', 'alpha'}}) the linear model's as horizontal lines;
    `window_text` says what a point stands for."""
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8.5, 6.2), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, s) in enumerate(series.items()):
        c = colors[i % len(colors)]
        for ax, key, std_key in ((top, "delay_s", "delay_std_s"), (bottom, "alpha", "alpha_std")):
            y = np.asarray(s[key], dtype=float)
            sd = np.asarray(s[std_key], dtype=float)
            ax.plot(s["t_s"], y, "o-", color=c, ms=4, label=f"{label} (identified, 1 sigma)")
            changed = np.asarray(s["changed"], dtype=bool)
            ax.plot(np.asarray(s["t_s"])[changed], y[changed], "o", ms=6, mfc="white", color=c)
            ax.fill_between(s["t_s"], y - sd, y + sd, color=c, alpha=0.18, lw=0)
            model = s.get(f"model_{key}")
            if model is not None and np.isfinite(model).any():
                ax.plot(s["t_s"], model, "x:", color=c, ms=6,
                        label=f"{label} (identified model)")
            lin = (linear.get(label) or {}).get(key)
            if lin is not None and np.isfinite(lin):
                ax.axhline(lin, color=c, ls="--", lw=1.0, label=f"{label} (linear model)")
    for ax in (top, bottom):
        for t, what in onsets:
            ax.axvline(t, color="0.25", ls=":", lw=1.2,
                       label=f"faults: {what} (t = {t:g} s)" if ax is top else None)
        ax.grid(True, alpha=0.3)
    top.set_ylabel("common delay margin (s)")
    bottom.set_ylabel("disk margin alpha")
    bottom.set_xlabel(f"sim time (s) at the window's centre; {window_text}; open: the faults "
                      f"changed inside the window")
    top.legend(fontsize=7, loc="best")
    top.set_ylim(bottom=0.0)
    bottom.set_ylim(bottom=0.0)
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)
