"""The C frame of the shipped laws (`controllers._kernels`) against their Python definitions
(`python_update`): the same outputs and the same state, to rounding, on random inputs with
non-finite values and extreme law states; the fast path is built and in use, shares the state
with the Python code (either may run any frame), and declines inputs it does not take."""

from __future__ import annotations

import copy
import os
import pickle
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from controllers import kernels
from controllers.adaptive import DFMRACLaw
from controllers.baseline import BaselineLaw
from controllers.design import PLANT_STATES, Design
from controllers.law import make_law
from harness.flight.design import design_from_trim

needs_kernels = pytest.mark.skipif(kernels.KERNELS is None,
                                   reason=f"C frame not in use: {kernels.KERNELS_ERROR}")
# the kernel sums products in index order, numpy's BLAS in blocks: they differ by rounding,
# relative to the size of the terms summed (O(1) here: states in SI and deg), and a sum that
# cancels to 0 (e = x - x_m at engagement) differs by that rounding; states are compared after
# hundreds of frames of feedback
RTOL = 1e-9
SCRATCH = ("out", "e_dtg", "y_idx", "gt_kg", "kappa")  # the kernel's own or copies


@pytest.fixture(scope="module")
def design(trim_800ft_alpha3, sim) -> Design:
    return design_from_trim(trim_800ft_alpha3, sim)


# (law name, gain overrides): every branch of the C frame
CONFIGS = [
    ("baseline", {}),
    ("dfmrac_alr", {}),                                  # K_1e, K_2e stacked, scalar kappa
    ("dfmrac", {}),                                      # kappa_m = 0: no ALR term
    ("dfmrac_alr", {"tau1e_s": 0.25}),                   # two delay lines
    ("dfmrac_alr", {"kappa12": 0.002}),                  # stacked, kappa per row
    ("mrac", {}),                                        # e-modification and ALR (eq 33)
    ("mrac", {"e_sigma": 0.0, "k_grad": 0.0, "sigma": 0.5}),
    ("mrac", {"e_sigma": 0.0, "k_grad": 0.0}),           # no modification: no division
]
IDS = [f"{n}-{'-'.join(p) or 'default'}" for n, p in CONFIGS]


def _inputs(design: Design, frames: int, seed: int, bad: bool = False):
    """Sensor frames and rate commands: a random walk about trim; with `bad`, a tenth of the
    frames carry an inf, -inf or NaN (no huge finite values: whether a sum of those overflows
    depends on the order it is summed in; with only inf and NaN it does not)."""
    rng = np.random.default_rng(seed)
    ys = np.zeros((frames, len(design.sensor_fields)))
    idx = [design.sensor_fields.index(f) for f in PLANT_STATES]
    walk = np.cumsum(rng.normal(scale=0.02, size=(frames, 6)), axis=0)
    ys[:, idx] = design.trim_plant + walk * np.array([5.0, 2.0, 2.0, 1.0, 1.0, 1.0])
    cmds = rng.normal(scale=0.1, size=(frames, 3))
    if bad:
        for arr, cols in ((ys, idx), (cmds, [0, 1, 2])):
            for k in rng.choice(frames, size=frames // 10, replace=False):
                arr[k, rng.choice(cols)] = rng.choice([np.inf, -np.inf, np.nan])
    return ys, cmds


def _state(law) -> dict[str, np.ndarray]:
    """Every array the C frame reads or writes (its spec), the ring indices and `_started`."""
    spec = law._kernel_spec()
    out = {k: v for k, v in spec.items() if isinstance(v, np.ndarray) and k not in SCRATCH}
    for i, g in enumerate(spec.get("gain_laws", [])):
        out.update({f"gain{i}.{k}": v for k, v in g.items()
                    if isinstance(v, np.ndarray) and k not in SCRATCH})
        out[f"gain{i}.k"] = np.array(g["line"]._k)
    if "w_line" in spec:
        out["w.k"] = np.array(spec["w_line"]._k)
    out["started"] = np.array(law.servo._started)
    return out


def _close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    """Equal to rounding: the same non-finite entries, finite ones within RTOL of the larger
    of 1 and the two arrays' finite magnitudes (a difference of summation order is relative to
    the terms summed, not to the sum)."""
    fa, fb = np.isfinite(a), np.isfinite(b)
    np.testing.assert_array_equal(fa, fb, err_msg=f"{what}: finite entries differ")
    np.testing.assert_array_equal(a[~fa], b[~fb], err_msg=f"{what}: non-finite entries differ")
    if fa.any():
        scale = max(np.max(np.abs(a[fa])), np.max(np.abs(b[fb])), 1.0)
        np.testing.assert_allclose(a[fa], b[fb], rtol=RTOL, atol=RTOL * scale, err_msg=what)


def _extreme_states(law, ref, seed: int) -> None:
    """Set the same states in `law` and `ref`: weights, gains, their delay lines, integrators
    and reference state to values from 1e-300 to 1e150 of both signs; both started."""
    rng = np.random.default_rng(seed)
    state, state_ref = _state(law), _state(ref)
    for key in ("z", "weights", "w_history", "gains", "gain0.history", "gain1.history"):
        if key in state:
            v = rng.choice([-1.0, 1.0], state[key].shape) * 10.0 ** rng.uniform(
                -300, 150, state[key].shape)
            state[key][...] = v
            state_ref[key][...] = v
    law.servo._started = ref.servo._started = True


def _twins(design: Design, name: str, params: dict):
    law, ref = make_law(name, design, **params), make_law(name, design, **params)
    assert law._kernel is not None, f"{name} {params}: no C frame"
    return law, ref


def _compare(law, ref, ys, cmds) -> None:
    for k, (y, c) in enumerate(zip(ys, cmds, strict=True)):
        u, u_ref = law.update(k * 0.005, y, c), ref.python_update(k * 0.005, y, c)
        _close(u, u_ref, f"frame {k}: channels")
        state = _state(law)
        for key, v in _state(ref).items():
            _close(state[key], v, f"frame {k}: {key}")


def test_kernel_extension_is_built() -> None:
    """CI builds the extension (`pip install -e .`); a silently failed build fails here."""
    if os.environ.get("HARNESS_ALLOW_PURE_PYTHON") == "1" or (
            os.environ.get("HARNESS_PURE_PYTHON") == "1"):
        pytest.skip("HARNESS_ALLOW_PURE_PYTHON=1: the Python-only laws are accepted")
    assert kernels.KERNELS is not None, f"C frame missing: {kernels.KERNELS_ERROR}"


def test_harness_pure_python_turns_the_law_kernels_off(design: Design) -> None:
    probe = ("from controllers import kernels; "
             "print(kernels.KERNELS is None, kernels.KERNELS_ERROR)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env={**os.environ, "HARNESS_PURE_PYTHON": "1"}, check=True).stdout
    assert out.startswith("True") and "HARNESS_PURE_PYTHON=1" in out


@needs_kernels
@pytest.mark.parametrize(("name", "params"), CONFIGS, ids=IDS)
def test_kernel_is_the_python_definition_on_random_inputs(design, name, params) -> None:
    law, ref = _twins(design, name, params)
    _compare(law, ref, *_inputs(design, 300, seed=3))


@needs_kernels
@pytest.mark.parametrize(("name", "params"), CONFIGS, ids=IDS)
def test_kernel_is_the_python_definition_on_non_finite_inputs(design, name, params) -> None:
    law, ref = _twins(design, name, params)
    with np.errstate(invalid="ignore", over="ignore"):
        _compare(law, ref, *_inputs(design, 200, seed=4, bad=True))


@needs_kernels
@pytest.mark.parametrize(("name", "params"), CONFIGS, ids=IDS)
def test_kernel_is_the_python_definition_at_extreme_law_states(design, name, params) -> None:
    """Weights, gains, their delay lines, integrators and reference state set to values from
    1e-300 to 1e150 of both signs, the same in both laws (up to where a product of two
    such values stays finite: beyond it, whether a sum overflows depends on its order)."""
    law, ref = _twins(design, name, params)
    _extreme_states(law, ref, seed=5)
    _compare(law, ref, *_inputs(design, 60, seed=6))


@needs_kernels
def test_either_path_may_run_any_frame_and_reset_restarts_both(design) -> None:
    """The state is the Python objects': alternating the C frame and the Python code is the
    Python code, and a reset law's C frames repeat a fresh law's bit for bit."""
    ys, cmds = _inputs(design, 300, seed=7)
    law, ref = _twins(design, "dfmrac_alr", {})
    for k, (y, c) in enumerate(zip(ys, cmds, strict=True)):
        u = law.update(0.0, y, c) if k % 3 else law.python_update(0.0, y, c)
        _close(u, ref.python_update(0.0, y, c), f"frame {k}")
    law.reset()
    fresh = make_law("dfmrac_alr", design)
    for y, c in zip(ys[:100], cmds[:100], strict=True):
        np.testing.assert_array_equal(law.update(0.0, y, c), fresh.update(0.0, y, c))


@needs_kernels
def test_kernel_declines_what_it_does_not_take(design) -> None:
    """Lists, integer arrays and a command of the wrong length go to the Python code, which
    converts (or refuses) them as before; float32 frames (the wire's precision) are taken."""
    law, ref = _twins(design, "mrac", {})
    ys, cmds = _inputs(design, 3, seed=8)
    assert not law._kernel(list(ys[0]), cmds[0])
    assert not law._kernel(ys[0], cmds[0, :2])
    assert not law._kernel(ys[0].astype(np.int64), cmds[0])
    y32, c32 = ys[0].astype(np.float32), cmds[0].astype(np.float32)
    assert law._kernel(y32, c32)
    _close(law._kernel_out, ref.python_update(0.0, y32, c32), "float32 inputs")
    _close(law.update(0.0, list(ys[1]), list(cmds[1])), ref.python_update(0.0, ys[1], cmds[1]),
           "list inputs")
    with pytest.raises(ValueError):
        law.update(0.0, ys[2], cmds[2, :2])


@needs_kernels
def test_kernel_takes_strided_vectors(design) -> None:
    """A row of a column selection (``table[:, order]`` is Fortran-ordered) and a
    reversed or every-other view are vectors too: the C frame takes them, as it takes
    contiguous ones, and agrees with the Python code (`harness bench law` feeds it such rows)."""
    law, ref = _twins(design, "dfmrac_alr", {})
    ys, cmds = _inputs(design, 50, seed=12)
    wide = np.zeros((len(ys), 2 * ys.shape[1]))
    wide[:, ::2] = ys
    selected = wide[:, list(range(0, wide.shape[1], 2))]
    reversed_cmds = np.ascontiguousarray(cmds[:, ::-1])[:, ::-1]
    assert not selected[0].flags.c_contiguous and not reversed_cmds[0].flags.c_contiguous
    for k in range(len(ys)):
        y = selected[k] if k % 2 else wide[k, ::2]
        assert law._kernel(y, reversed_cmds[k]), f"frame {k}: strided inputs declined"
        _close(law._kernel_out, ref.python_update(0.0, ys[k], cmds[k]), f"frame {k}")


def test_only_the_shipped_classes_and_their_scalar_gains_get_a_c_frame(design) -> None:
    """A subclass (a user's law) may change anything, so it runs its Python code; so does a
    configuration the C frame does not cover (a matrix Xi of eqs 154-155)."""

    class MyLaw(DFMRACLaw):
        pass

    assert MyLaw(design)._kernel is None
    dp = replace(design.dfmrac, xi11=0.2, xi21=0.1)        # block-diagonal Xi: no C frame
    assert DFMRACLaw(design, dp)._kernel is None
    if kernels.KERNELS is not None:
        assert BaselineLaw(design)._kernel is not None


@needs_kernels
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_law_runs_python_and_leaves_the_original_alone(design, how) -> None:
    """The C frame holds the original's arrays: a copy (deepcopy, pickle) must not share it."""
    ys, cmds = _inputs(design, 100, seed=9)
    law, ref = _twins(design, "dfmrac_alr", {})
    twin = copy.deepcopy(law) if how == "deepcopy" else pickle.loads(pickle.dumps(law))
    assert twin._kernel is None and law._kernel is not None
    for y, c in zip(ys, cmds, strict=True):
        twin.update(0.0, y, c)
        _close(law.update(0.0, y, c), ref.python_update(0.0, y, c), "original")


def test_frobenius_is_numpys_norm_bit_for_bit():
    """The signals' |W|, |K_1e|, |K_2e| (controllers.adaptive.frobenius) are
    float(np.linalg.norm(a)) bit for bit: C-ordered, transposed and strided arrays, magnitudes
    1e-150..1e150, inf and NaN."""
    import math

    from controllers.adaptive import frobenius

    rng = np.random.default_rng(7)
    for shape in ((7,), (8, 3), (12, 3), (30, 5)):
        for _ in range(500):
            a = rng.normal(size=shape) * 10.0 ** rng.uniform(-150, 150)
            for view in (a, a.T, a[::2]):
                assert frobenius(view) == float(np.linalg.norm(view))
        assert frobenius(np.full(shape, np.inf)) == math.inf
        a = rng.normal(size=shape)
        a.flat[0] = np.nan
        assert math.isnan(frobenius(a))
