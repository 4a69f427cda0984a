"""Property-based tests of parameter validation (hypothesis), no rclpy."""

import math

from hypothesis import given, settings, strategies as st
import pytest

from bolt_vib_ros.core import BoltParameters, PARAMETER_TABLE, ParameterError, Simulator

MODEL_SPECS = [s for s in PARAMETER_TABLE if s.group == 'model']

anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10**12, max_value=10**12),
    st.booleans(), st.text(max_size=8), st.none(), st.lists(st.floats(), max_size=2))


@pytest.mark.parametrize('spec', MODEL_SPECS, ids=lambda s: s.name)
@settings(max_examples=60, deadline=None)
@given(value=anything)
def test_any_value_is_accepted_or_rejected_with_its_name(spec, value):
    try:
        params = BoltParameters(**{spec.name: value})
    except ParameterError as exc:
        assert spec.name in str(exc) or 'preload' in str(exc)
        return
    # Accepted: the stored value passes the table's own check.
    assert spec.check(getattr(params, spec.name)) is None
    if isinstance(value, float):
        assert math.isfinite(value)


@settings(max_examples=40, deadline=None)
@given(dt=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5)))
def test_dt_is_accepted_only_inside_the_stability_bound(dt):
    params = BoltParameters()
    try:
        checked = params.check_dt(dt)
    except ParameterError as exc:
        assert 'dt' in str(exc)
        return
    assert 0 < checked <= params.max_stable_dt()


@settings(max_examples=25, deadline=None)
@given(preload=st.floats(1.0, 200.0), level=st.floats(0.0, 2000.0),
       frequency=st.floats(50.0, 2000.0), v_min=st.floats(1e-6, 1e-3))
def test_accepted_parameters_integrate_to_a_finite_state(preload, level, frequency, v_min):
    params = BoltParameters(preload=preload, accel_amplitude=level, frequency=frequency,
                            v_min=v_min)
    sim = Simulator(params, dt=1e-6)
    chunk = sim.advance(5000, decimation=500)
    assert not chunk.diverged
    assert all(math.isfinite(v) for v in sim.state)
    assert chunk.samples.shape[0] == 10


def test_a_value_just_outside_a_range_is_shown_with_the_digits_that_make_it_so():
    from bolt_vib_ros.core.parameters import PARAMETERS, ParameterSpec
    edge = 10.0 ** math.log10(0.0005)               # 0.0004999999999999999
    assert edge < 0.0005
    assert ParameterSpec('release_period', 0.0025, 's', '', 0.0005, 0.01).check(edge) == (
        'release_period = 0.0004999999999999999 is outside the allowed range '
        '[0.0005, 0.01] s')
    assert PARAMETERS['preload'].check(-5.0) == (
        'preload = -5 is outside the allowed range [0.1, 1000] N')
