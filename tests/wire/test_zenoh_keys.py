"""The zenoh side of the wire: keys and how an answer carries its status (no session is opened here)."""

import pytest

from service.wire.zenoh import encoding, plan_key, request_key, retry_after_of, status_of


def test_keys_take_one_plain_chunk_per_id():
    assert request_key("pr2", "r-1.a_b") == "handover/v1/requests/pr2/r-1.a_b"
    assert plan_key("pr2", "r1") == "handover/v1/plans/pr2/r1"
    for bad in ("", "a/b", "*", "**", "a$b", "a?b", "a#b"):
        with pytest.raises(ValueError, match="robot_id must be"):
            request_key(bad, "r1")


def test_answers_carry_their_status_in_the_encoding():
    assert encoding(422) == "application/json;status=422" and status_of(encoding(200)) == 200
    assert status_of("zenoh/bytes") is None and status_of("application/json") is None


def test_a_shedding_planners_answer_says_when_to_come_back():
    assert encoding(503, 2) == "application/json;status=503;retry-after=2"
    assert status_of(encoding(503, 2)) == 503 and retry_after_of(encoding(503, 2)) == 2
    assert retry_after_of(encoding(503)) is None and retry_after_of("zenoh/bytes") is None
