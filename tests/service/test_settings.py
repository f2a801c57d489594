"""Service settings from HANDOVER_* environment variables."""

import pytest

from service.settings import Settings


def test_defaults_without_variables():
    settings = Settings.from_env({})
    assert (settings.host, settings.port, settings.workers) == ("127.0.0.1", 8000, 2)
    assert (settings.max_candidates, settings.max_human_ik_targets, settings.plan_time_budget_s) == (
        500_000,
        2_000_000,
        30.0,
    )


def test_variables_override_and_are_validated():
    settings = Settings.from_env({"HANDOVER_PORT": "9001", "HANDOVER_PLAN_TIME_BUDGET_S": "2.5", "OTHER": "x"})
    assert settings.port == 9001 and settings.plan_time_budget_s == 2.5
    with pytest.raises(ValueError, match=r"HANDOVER_WORKERS: .*greater than or equal to 1"):
        Settings.from_env({"HANDOVER_WORKERS": "0"})
    with pytest.raises(ValueError, match="HANDOVER_PLAN_TIME_BUDGET_S"):
        Settings.from_env({"HANDOVER_PLAN_TIME_BUDGET_S": "nan"})


def test_torch_threads_default_to_the_cores_shared_among_the_workers(monkeypatch):
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: {0, 1, 2, 3})
    assert Settings(workers=2).intra_op_threads() == 2
    assert Settings(workers=3).intra_op_threads() == 1
    assert Settings(workers=8).intra_op_threads() == 1
    assert Settings(workers=2, torch_threads=3).intra_op_threads() == 3
