"""Property tests (Hypothesis) of calibrations: exact points give back their k; any accepted request stores a
finite, positive k or is refused naming its field (the fuzzer once found inf points that stored a NaN)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from burrowlab.calibrations import service
from burrowlab.calibrations.schemas import CalibrationCreate
from burrowlab.db import make_engine, make_sessionmaker
from burrowlab.errors import Invalid
from burrowlab.robot.sensing import fit_k
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

field_norms = st.lists(st.floats(1.0, 1e5), min_size=2, max_size=50)


@settings(max_examples=100, deadline=None)
@given(st.floats(1.0, 1e6), field_norms)
def test_exact_points_give_back_their_k(k, norms):
    b = np.asarray(norms)
    fit = fit_k(b, k / b)
    assert fit.k == pytest.approx(k, rel=1e-9)
    assert fit.rmse_cm <= 1e-9 * max(1.0, float(np.max(k / b)))


@pytest.fixture
def sessions(data_dir):
    engine = make_engine(f"sqlite:///{data_dir / 'burrowlab.db'}")
    yield make_sessionmaker(engine)
    engine.dispose()


any_float = st.floats(allow_nan=True, allow_infinity=True)
raw_points = st.lists(
    st.tuples(st.floats(1e-3, 1e6) | any_float, st.floats(1e-300, 1000.0) | any_float), min_size=0, max_size=6
)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw_points)
def test_any_request_stores_a_finite_positive_k_or_is_refused(sessions, points):
    try:
        request = CalibrationCreate(name="prop", points=points)
    except ValidationError as error:
        assert all(e["loc"][0] == "points" for e in error.errors())
        return
    try:
        with sessions.begin() as session:
            stored = service.create_calibration(session, request=request)
            k, rmse = stored.k, stored.rmse_cm
    except Invalid as error:
        assert error.loc == ("body", "points")
        return
    assert math.isfinite(k) and k > 0 and math.isfinite(rmse)


in_bounds_points = st.lists(st.tuples(st.floats(1e-2, 1e6), st.floats(1e-6, 1000.0)), min_size=2, max_size=6)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(in_bounds_points)
def test_points_within_the_bounds_always_store_a_finite_positive_k(sessions, points):
    """The path above that reaches the database, on every example (random input rarely gets that far)."""
    with sessions.begin() as session:
        stored = service.create_calibration(session, request=CalibrationCreate(name="prop", points=points))
        assert math.isfinite(stored.k) and stored.k > 0 and math.isfinite(stored.rmse_cm)
