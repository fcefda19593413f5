"""The hosted shipped laws' frame and mixing in one C call (`CheckedLaw.segments_step`, on
`LawFrame.segments`) against `update` and `Design.segment_commands` apart: the same segments
and the same law-fault line, on random inputs with non-finite values and at extreme law
states; a law without a C frame, and inputs the C frame declines, take the Python route."""

from __future__ import annotations

import numpy as np
import pytest
from test_law_kernels import (
    CONFIGS,
    IDS,
    _close,
    _extreme_states,
    _inputs,
    _state,
    needs_kernels,
)

from controllers import kernels
from controllers.adaptive import DFMRACLaw
from controllers.law import make_law
from harness.core.errors import LawFault
from harness.flight.design import design_from_trim
from harness.ground.laws import CheckedLaw


@pytest.fixture(scope="module")
def design(trim_800ft_alpha3, sim):
    return design_from_trim(trim_800ft_alpha3, sim)


def _checked(design, name: str, params: dict) -> CheckedLaw:
    return CheckedLaw(name, make_law(name, design, **params), design.channels)


def _outcome(run, *args):
    """The segments (16,) of `run(*args)`, or the law-fault line it raised."""
    try:
        return run(*args)
    except LawFault as exc:
        return str(exc)


def _fly_both(design, fused, apart, ys, cmds) -> int:
    """Each frame through `segments_step` and through update + segment_commands: the same
    segments bit for bit (the same C frame, and the AirSTAR mixing selects: its products are
    exact in any order) or the same fault line. Returns the frames that faulted."""
    step = fused.segments_step(design)
    assert step is not None
    faults = 0
    for k, (y, c) in enumerate(zip(ys, cmds, strict=True)):
        t = k * 0.005
        got = _outcome(step, t, y, c)
        want = _outcome(lambda *a: design.segment_commands(apart.update(*a)), t, y, c)
        if isinstance(want, str):
            faults += 1
            assert got == want, f"frame {k}"
        else:
            np.testing.assert_array_equal(got, want, err_msg=f"frame {k}")
        for key, v in _state(apart.law).items():
            np.testing.assert_array_equal(_state(fused.law)[key], v, err_msg=f"frame {k}: {key}")
    return faults


@needs_kernels
@pytest.mark.parametrize(("name", "params"), CONFIGS, ids=IDS)
def test_segments_step_is_update_then_mixing(design, name, params) -> None:
    fused, apart = _checked(design, name, params), _checked(design, name, params)
    assert _fly_both(design, fused, apart, *_inputs(design, 200, seed=21)) == 0


@needs_kernels
@pytest.mark.parametrize(("name", "params"), CONFIGS, ids=IDS)
def test_segments_step_faults_as_update_does_on_non_finite_inputs(design, name, params) -> None:
    fused, apart = _checked(design, name, params), _checked(design, name, params)
    with np.errstate(invalid="ignore", over="ignore"):
        faults = _fly_both(design, fused, apart, *_inputs(design, 200, seed=22, bad=True))
    assert faults > 0  # the inputs do reach the channels: the fault path is exercised


@needs_kernels
@pytest.mark.parametrize(("name", "params"), CONFIGS, ids=IDS)
def test_segments_step_at_extreme_law_states(design, name, params) -> None:
    """States from 1e-300 to 1e150 of both signs, as the C frame's own test sets them."""
    fused, apart = _checked(design, name, params), _checked(design, name, params)
    _extreme_states(fused.law, apart.law, seed=23)
    with np.errstate(invalid="ignore", over="ignore"):
        _fly_both(design, fused, apart, *_inputs(design, 60, seed=24))


@needs_kernels
def test_segments_step_against_the_python_definition(design) -> None:
    """Against `python_update` and numpy's mixing: equal to rounding."""
    fused = _checked(design, "dfmrac_alr", {})
    ref = make_law("dfmrac_alr", design)
    step = fused.segments_step(design)
    ys, cmds = _inputs(design, 300, seed=25)
    for k, (y, c) in enumerate(zip(ys, cmds, strict=True)):
        _close(step(0.0, y, c), design.segment_commands(ref.python_update(0.0, y, c)),
               f"frame {k}")


@needs_kernels
def test_a_dense_mixing_sums_in_index_order(design) -> None:
    """Any mixing, not only the AirSTAR selection: within rounding of numpy's product."""
    rng = np.random.default_rng(26)
    mixing, offset = rng.normal(size=(16, len(design.channels))), rng.normal(size=16)
    law, twin = make_law("baseline", design), make_law("baseline", design)
    run, segments = law.segments_frame(mixing, offset)
    ys, cmds = _inputs(design, 50, seed=27)
    for y, c in zip(ys, cmds, strict=True):
        assert run(y, c) is True
        _close(segments, mixing @ twin.update(0.0, y, c) + offset, "dense mixing")


@needs_kernels
def test_declined_inputs_take_the_python_route(design) -> None:
    """Lists are not buffers: the C call runs nothing, the step runs update and the mixing
    (the law's Python definition, so to rounding)."""
    fused, apart = _checked(design, "mrac", {}), _checked(design, "mrac", {})
    step = fused.segments_step(design)
    ys, cmds = _inputs(design, 5, seed=28)
    run, _ = make_law("mrac", design).segments_frame(design.mixing, design.segment_offset)
    assert run(list(ys[0]), cmds[0]) is False
    for y, c in zip(ys, cmds, strict=True):
        _close(step(0.0, list(y), list(c)), design.segment_commands(apart.update(0.0, y, c)),
               "list inputs")


@needs_kernels
def test_the_c_call_checks_its_configuration(design) -> None:
    law = make_law("baseline", design)
    frame = law._kernel.__self__
    ys, cmds = _inputs(design, 1, seed=29)
    with pytest.raises(ValueError, match="mix"):
        frame.segments(ys[0], cmds[0])
    with pytest.raises(ValueError, match="not a C-contiguous"):
        frame.mix({"mixing": np.zeros((16, 2)), "offset": np.zeros(16),
                   "segments": np.zeros(16)})
    law.segments_frame(design.mixing, design.segment_offset)
    with pytest.raises(ValueError, match="already"):
        law.segments_frame(design.mixing, design.segment_offset)


def test_a_law_without_a_c_frame_has_no_segments_step(design) -> None:
    class MyLaw(DFMRACLaw):
        pass

    assert CheckedLaw("mine", MyLaw(design), design.channels).segments_step(design) is None
    if kernels.KERNELS is None:
        assert _checked(design, "baseline", {}).segments_step(design) is None


@needs_kernels
def test_a_hosted_shipped_law_flies_its_frames_in_the_one_call(design, monkeypatch) -> None:
    """The ground's hosted step of a shipped law does not fall back to update +
    segment_commands while the C frame is built (as a silent fallback would)."""
    from controllers.design import Design
    from harness.ground.process import hosted_law
    from harness.link import codec

    hosted = hosted_law("dfmrac_alr", design.to_dict())
    ys, cmds = _inputs(design, 20, seed=30)

    def refused(self, channel_cmd):
        raise AssertionError("segment_commands called: the one C call was not used")

    monkeypatch.setattr(Design, "segment_commands", refused)
    y = np.zeros(codec.N_MEASUREMENTS)
    order = [codec.MEASUREMENT_FIELDS.index(f) for f in design.sensor_fields]
    for k, (row, c) in enumerate(zip(ys, cmds, strict=True)):
        y[order] = row
        assert hosted.step(codec.DownlinkFrame(k * 5000, y.copy(), c)).shape == (16,)
