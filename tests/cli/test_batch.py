"""`handover batch`: every line gets one record (answers equal to planning the request directly, bad lines and
planning errors as error records with their line and location), resumption after a crash, and the command."""

import json

import pytest
from typer.testing import CliRunner

import service.batch.runner as runner
from service.batch.engine import Engine
from service.batch.files import BatchFileError
from service.batch.runner import run_batch
from service.cli.main import app
from service.runtime.planning import run_evaluate, run_plan
from service.wire import EvaluateRequest, PlanRequest
from tests.live import TINY_PLAN

HERE = Engine(processes=1)
POSE = {"position": {"x": 0.4, "y": -0.4, "z": 1.1}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
TOOL = {"position": {"x": 0.063, "y": 0.0, "z": 0.065}, "orientation": {"x": -0.1494, "y": 0.9888, "z": 0.0, "w": 0.0}}
TINY_EVALUATE = {"object": "mug", "human_resolution": TINY_PLAN["human_resolution"], "world_T_object": POSE}
TINY_EVALUATE["object_T_tool"] = TOOL


def without_timings(response: dict) -> dict:
    return {k: v for k, v in response.items() if k != "timings_s"}


def write_lines(path, lines: list) -> None:
    """JSON lines: dicts and lists as JSON, text and bytes as they are."""
    encoded = [line.encode() if isinstance(line, str) else line for line in lines]
    path.write_bytes(b"".join((x if isinstance(x, bytes) else json.dumps(x).encode()) + b"\n" for x in encoded))


def records(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def by_line(path) -> dict[int, dict]:
    found = records(path)
    assert len({r["line"] for r in found}) == len(found), "one record per line"
    return {r["line"]: r for r in found}


def test_every_line_gets_one_record_answers_as_planned_directly_and_errors_located(tmp_path):
    requests, results = tmp_path / "requests.jsonl", tmp_path / "results.jsonl"
    write_lines(
        requests,
        [
            {"id": "plan", "plan": TINY_PLAN},
            {"evaluate": TINY_EVALUATE},  # no id: known by its line number
            "",  # blank lines are no requests
            "{not json",
            {"id": "bounds", "plan": {**TINY_PLAN, "top_k": 0}},
            {"id": "both", "plan": TINY_PLAN, "evaluate": TINY_EVALUATE},
            {"id": "plan", "plan": TINY_PLAN},
            {"id": "spoon", "plan": {**TINY_PLAN, "object": "spoon"}},
            {"id": "goal", "evaluate": {**TINY_EVALUATE, "goals": ["nowhere"]}},
            [1, 2],
            b'{"plan": "\xff"}',
        ],
    )
    summary = run_batch(requests, results, HERE, progress=False)
    found = by_line(results)
    assert sorted(found) == [1, 2, 4, 5, 6, 7, 8, 9, 10, 11]
    assert summary.answered == {200: 2, 422: 8} and summary.skipped == 0
    assert summary.bad_lines == [4, 5, 6, 7, 10, 11]

    plan, evaluation = found[1], found[2]
    assert (plan["id"], plan["status"], evaluation["id"], evaluation["status"]) == ("plan", 200, "2", 200)
    assert set(plan) == {"id", "line", "status", "plan"} and set(evaluation) == {"id", "line", "status", "evaluate"}
    direct = run_plan(PlanRequest.model_validate(TINY_PLAN)).model_dump(mode="json")
    assert without_timings(plan["plan"]) == without_timings(direct)
    assert evaluation["evaluate"] == run_evaluate(EvaluateRequest.model_validate(TINY_EVALUATE)).model_dump(mode="json")

    def error(line: int) -> tuple[str, int, list[tuple[tuple, str]]]:
        record = found[line]
        assert set(record) == {"id", "line", "status", "error"}
        return record["id"], record["status"], [(tuple(d["loc"]), d["type"]) for d in record["error"]["detail"]]

    assert error(4) == ("4", 422, [((), "json_invalid")])
    assert error(5) == ("bounds", 422, [(("plan", "top_k"), "greater_than_equal")])
    assert error(6) == ("both", 422, [((), "value_error")])
    assert "exactly one of 'plan' or 'evaluate'" in found[6]["error"]["detail"][0]["msg"]
    assert error(7) == ("plan", 422, [(("id",), "duplicate_id")])
    assert "first on line 1" in found[7]["error"]["detail"][0]["msg"]
    assert error(8) == ("spoon", 422, [(("plan", "object"), "unknown_name")])  # found by the planning side
    assert error(9) == ("goal", 422, [(("evaluate", "goals", 0), "unknown_name")])
    assert error(10) == ("10", 422, [((), "model_type")])
    assert error(11) == ("11", 422, [((), "json_invalid")]) and "no UTF-8" in found[11]["error"]["detail"][0]["msg"]


def test_an_unexpected_error_is_a_record_not_the_end_of_the_batch(tmp_path, monkeypatch):
    requests, results = tmp_path / "requests.jsonl", tmp_path / "results.jsonl"
    write_lines(requests, [{"id": "a", "plan": TINY_PLAN}, {"id": "b", "evaluate": TINY_EVALUATE}])

    def broken(request, deadline=None):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("service.runtime.planning.run_plan", broken)
    run_batch(requests, results, HERE, progress=False)
    found = by_line(results)
    assert found[1]["status"] == 500 and found[1]["error"]["detail"][0] == {
        "loc": [],
        "msg": "ZeroDivisionError: a bug",
        "type": "internal_error",
    }
    assert found[2]["status"] == 200


def test_resuming_skips_answered_requests_and_cuts_a_half_written_last_line(tmp_path, monkeypatch):
    requests, results = tmp_path / "requests.jsonl", tmp_path / "results.jsonl"
    lines = [{"id": f"r{top_k}", "plan": {**TINY_PLAN, "top_k": top_k}} for top_k in (1, 2, 3)]
    write_lines(requests, lines[:2])
    run_batch(requests, results, HERE, progress=False)
    kept = results.read_text()
    # The crash: the third request's record half written.
    write_lines(requests, lines)
    results.write_text(kept + '{"id": "r3", "line": 3, "status": 200, "plan": {"obj')
    answered = []
    answer = runner.answer
    monkeypatch.setattr(runner, "answer", lambda line: (answered.append(line.id), answer(line))[1])
    summary = run_batch(requests, results, HERE, progress=False)
    assert answered == ["r3"] and summary.skipped == 2 and summary.answered == {200: 1}
    text = results.read_text()
    assert text.startswith(kept) and text.endswith("\n")
    assert [r["id"] for r in records(results)] == ["r1", "r2", "r3"]
    assert len(records(results)[2]["plan"]["plans"]) == 3
    # Nothing left to do: a third run appends nothing.
    assert run_batch(requests, results, HERE, progress=False).skipped == 3 and results.read_text() == text


def test_a_results_file_with_a_foreign_line_is_not_appended_to(tmp_path):
    requests, results = tmp_path / "requests.jsonl", tmp_path / "results.jsonl"
    write_lines(requests, [{"plan": TINY_PLAN}])
    write_lines(results, ['{"id": "1", "line": 1, "status": 200}', "not a record", '{"id": "2", "status": 200}'])
    before = results.read_text()
    with pytest.raises(BatchFileError, match="line 2 is no JSON"):
        run_batch(requests, results, HERE, progress=False)
    assert results.read_text() == before


def test_the_batch_command_reports_what_it_did(tmp_path):
    requests, results = tmp_path / "requests.jsonl", tmp_path / "results.jsonl"
    write_lines(requests, [{"id": "a", "plan": TINY_PLAN}, "{"])
    invoke = ["batch", str(requests), "--out", str(results), "--processes", "1", "--no-progress"]
    result = CliRunner().invoke(app, invoke)
    assert result.exit_code == 0, result.output
    assert "2 recorded (1 with status 200, 1 with status 422), 0 skipped as already answered; bad lines: 2" in (
        result.output
    )
    assert "0 recorded (none), 2 skipped as already answered" in CliRunner().invoke(app, invoke).output
    missing = CliRunner().invoke(app, ["batch", str(tmp_path / "none.jsonl"), "--out", str(results)])
    assert missing.exit_code == 1 and "cannot read the requests" in missing.output
    both = CliRunner().invoke(app, [*invoke, "--ray", "auto"])
    assert both.exit_code == 2 and "not both" in both.output
