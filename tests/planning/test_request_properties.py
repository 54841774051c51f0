"""Property tests (Hypothesis) of plan requests: any JSON-like input is a valid request within the documented
bounds, or a ValidationError; nothing else escapes."""

from __future__ import annotations

import math

from burrowlab.planning.schemas import LoopCreate, PlanBurstCreate, PlanCreate
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**70), 2**70),
    st.text(max_size=4),
    st.none(),
    st.booleans(),
    st.lists(st.integers(), max_size=2),
)
plan_fields = [
    "target_height_cm",
    "steps",
    "model_id",
    "perturb_scale",
    "seed",
    "rate_hz",
    "max_evaluations_per_step",
    "method",
    "unknown",
]


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(plan_fields), values, max_size=5))
def test_a_plan_request_is_valid_within_bounds_or_refused(raw):
    try:
        plan = PlanCreate.model_validate(raw)
    except ValidationError:
        return
    assert 0 < plan.target_height_cm < 61 and 1 <= plan.steps <= 1000
    assert plan.model_id is None or 1 <= plan.model_id <= 2**63 - 1  # a bigger id overflowed SQLite (fuzzer)
    assert 0 <= plan.seed <= 2**32 - 1 and 0 < plan.rate_hz <= 100
    assert all(math.isfinite(v) for v in (plan.target_height_cm, plan.perturb_scale, plan.rate_hz))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.dictionaries(st.sampled_from(plan_fields), values, max_size=3), max_size=4))
def test_a_burst_is_all_valid_or_refused(requests):
    try:
        burst = PlanBurstCreate.model_validate({"requests": requests})
    except ValidationError:
        return
    assert 1 <= len(burst.requests) <= 256


@settings(max_examples=100, deadline=None)
@given(
    st.dictionaries(
        st.sampled_from(["target_height_cm", "rounds", "executions_per_round", "steps", "epochs", "seed", "model_id"]),
        values,
        max_size=4,
    )
)
def test_a_loop_request_is_valid_within_bounds_or_refused(raw):
    try:
        loop = LoopCreate.model_validate(raw)
    except ValidationError:
        return
    assert loop.model_id is None or 1 <= loop.model_id <= 2**63 - 1
    assert 1 <= loop.rounds <= 100 and 1 <= loop.executions_per_round <= 100 and 1 <= loop.epochs <= 10_000


@settings(max_examples=100, deadline=None)
@given(st.sampled_from([PlanCreate, LoopCreate]), st.integers(-5, 2**70))
def test_model_ids_fit_the_database_or_are_refused(model, model_id):
    """An id beyond SQLite's 64-bit integers overflowed the driver (a 500, found by the fuzzer)."""
    try:
        request = model(model_id=model_id)
    except ValidationError as error:
        assert error.errors()[0]["loc"] == ("model_id",)
        return
    assert 1 <= request.model_id <= 2**63 - 1
