"""Hostile documents, fuzzed: the bad-input catalogue in a random order, plus hypothesis-made
documents built to hurt (deep nesting, huge numbers, many keys, long keys and strings,
control characters), through the real app and worker pool.

After every case: no 500, a bounded answer (problem+json for an error), then ``/readyz``
reports full capacity and a valid plan answers 200 -- nothing a client sends may leave a
worker busy or the pool smaller. Bounded: ``HOSTILE_EXAMPLES`` hypothesis examples (default
15 in ``make test``) and ``HOSTILE_CATALOGUE`` catalogue rows (default 12, a seeded sample;
``make fuzz`` runs 400 examples and the whole catalogue twice).
"""

from __future__ import annotations

import json
import os
import random
import warnings
from collections.abc import Iterator
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_bad_inputs import (
    CATALOGUE,
    assert_full_capacity_and_planning,
    base,
    check_answer,
    send,
)

from service.http.app import create_app
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

pytestmark = pytest.mark.slow

EXAMPLES = int(os.environ.get("HOSTILE_EXAMPLES", "15"))
CATALOGUE_CASES = int(os.environ.get("HOSTILE_CATALOGUE", "12"))
ROUNDS = int(os.environ.get("HOSTILE_ROUNDS", "1"))
MAX_ERROR_BYTES = 40_000


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    settings_ = Settings(workers=1, queue_length=4, plan_time_budget_s=30.0)
    with TestClient(create_app(settings_), raise_server_exceptions=False) as c:
        yield c


def test_catalogue_in_a_random_order(client: TestClient) -> None:
    rng = random.Random(15)
    cases = [c for _ in range(ROUNDS) for c in rng.sample(CATALOGUE, len(CATALOGUE))]
    for case in cases[: max(0, CATALOGUE_CASES)]:
        try:
            check_answer(send(client, case), case)
        finally:
            assert_full_capacity_and_planning(client)


# --------------------------------------------------------------------------- hostile values

_control = st.text(alphabet=st.characters(max_codepoint=0x1F), min_size=1, max_size=20)
_scalar = st.one_of(
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0, -0.0, 5e-324, 1e308, -1e308, 2**53, 2**53 + 1, 10**309]),
    _control,
    st.builds(lambda n, c: c * n, st.integers(1, 20_000), st.sampled_from(["x", "\x00", "é"])),
    st.booleans(),
    st.none(),
)


@st.composite
def _nested(draw: st.DrawFn) -> Any:
    depth = draw(st.integers(1, 300))
    value: Any = draw(_scalar)
    for _ in range(depth):
        value = [value] if draw(st.booleans()) else {draw(_control | st.just("k")): value}
    return value


@st.composite
def _many_keys(draw: st.DrawFn) -> dict[str, Any]:
    count = draw(st.sampled_from([10, 60, 255, 257, 5000]))
    long = draw(st.sampled_from([1, 300, 50_000]))
    return {("k" * long if i == 0 else f"k{i}"): i for i in range(count)}


_hostile = st.one_of(_scalar, _nested(), _many_keys())

#: Where a hostile value is put: (path to a parent object, member name).
_PLACES = [
    ((), "extra"),
    (("options",), "max_waypoints"),
    (("options",), "points_per_ring"),
    (("options",), "densify_m"),
    (("options",), "unknown"),
    (("vehicle",), "turn_radius_m"),
    (("vehicle",), "max_range_m"),
    (("weights",), "length"),
    (("mission", "features", 2), "id"),
    (("mission", "features", 2, "properties"), "radius_m"),
    (("mission", "features", 2, "properties"), "colour"),
    (("mission", "features", 0, "geometry"), "coordinates"),
    (("mission",), "features"),
]


@st.composite
def hostile_documents(draw: st.DrawFn) -> bytes:
    doc = base()
    for _ in range(draw(st.integers(1, 3))):
        path, name = draw(st.sampled_from(_PLACES))
        node: Any = doc
        for part in path:  # an earlier draw may have replaced a parent: then skip
            if isinstance(node, dict) and isinstance(part, str):
                node = node.setdefault(part, {})
            elif isinstance(node, list) and isinstance(part, int) and part < len(node):
                node = node[part]
            else:
                node = None
        if isinstance(node, dict):
            node[name] = draw(_hostile)
    text = json.dumps(doc, ensure_ascii=draw(st.booleans()))
    return text.encode("utf-8", "surrogatepass")


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(body=hostile_documents())
def test_hostile_documents(client: TestClient, body: bytes) -> None:
    r = client.post("/v1/plans", content=body, headers={"content-type": "application/json"})
    try:
        assert r.status_code in (200, 400, 413, 422), (r.status_code, r.text[:500])
        if r.status_code != 200:
            assert r.headers["content-type"].startswith("application/problem+json")
            assert len(r.content) <= MAX_ERROR_BYTES, len(r.content)
            doc = r.json()
            assert len(doc["errors"]) <= 50
    finally:
        assert_full_capacity_and_planning(client)
