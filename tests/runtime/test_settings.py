"""Server settings: one model in sections, read from HANDOVER_* environment variables by pydantic-settings."""

import pytest

from service.runtime.errors import SettingsError
from service.runtime.settings import ComputeSettings, Settings, ZenohSettings
from service.runtime.threads import available_cores
from service.wire.zenoh import DEFAULT_ENDPOINT


@pytest.fixture(autouse=True)
def no_variables(monkeypatch):
    for name in Settings.env_names():
        monkeypatch.delenv(name, raising=False)


def test_defaults_without_variables():
    settings = Settings.from_env()
    assert (settings.http.host, settings.http.port) == ("127.0.0.1", 8000)
    assert settings.compute.workers == available_cores()  # the cores this process may use
    limits = settings.limits
    assert (limits.max_candidates, limits.max_human_ik_targets, settings.compute.plan_time_budget_s) == (
        500_000,
        2_000_000,
        30.0,
    )
    assert settings.zenoh == ZenohSettings(enabled=False, mode="peer", listen=[DEFAULT_ENDPOINT], connect=[])


def test_each_section_reads_its_own_variables_and_overrides_win(monkeypatch):
    monkeypatch.setenv("HANDOVER_HTTP_PORT", "9001")
    monkeypatch.setenv("HANDOVER_COMPUTE_PLAN_TIME_BUDGET_S", "2.5")
    monkeypatch.setenv("HANDOVER_LIMITS_MAX_CANDIDATES", "1000")
    monkeypatch.setenv("HANDOVER_LOG_LEVEL", "debug")
    monkeypatch.setenv("OTHER", "x")
    settings = Settings.from_env()
    assert settings.http.port == 9001 and settings.compute.plan_time_budget_s == 2.5
    assert settings.limits.max_candidates == 1000 and settings.log_level == "debug"
    overridden = Settings.from_env(http={"host": "0.0.0.0", "port": None}, compute={"workers": 3})
    assert (overridden.http.host, overridden.http.port, overridden.compute.workers) == ("0.0.0.0", 9001, 3)


def test_bad_variables_are_named(monkeypatch):
    monkeypatch.setenv("HANDOVER_COMPUTE_WORKERS", "0")
    with pytest.raises(SettingsError, match=r"HANDOVER_COMPUTE_WORKERS: .*greater than or equal to 1"):
        Settings.from_env()
    monkeypatch.delenv("HANDOVER_COMPUTE_WORKERS")
    monkeypatch.setenv("HANDOVER_COMPUTE_PLAN_TIME_BUDGET_S", "nan")
    with pytest.raises(SettingsError, match="HANDOVER_COMPUTE_PLAN_TIME_BUDGET_S"):
        Settings.from_env()


def test_an_unknown_variable_is_an_error_not_ignored(monkeypatch):
    monkeypatch.setenv("HANDOVER_PORT", "9001")  # the name before settings had sections
    with pytest.raises(SettingsError, match=r"unknown settings variable\(s\) \['HANDOVER_PORT'\]"):
        Settings.from_env()


def test_zenoh_endpoints_are_read_comma_separated_and_a_client_connects_to_loopback(monkeypatch):
    monkeypatch.setenv("HANDOVER_ZENOH_ENABLED", "true")
    monkeypatch.setenv("HANDOVER_ZENOH_MODE", "client")
    monkeypatch.setenv("HANDOVER_ZENOH_CONNECT", "tcp/10.0.0.1:7447, tcp/10.0.0.2:7447")
    monkeypatch.setenv("HANDOVER_ZENOH_LISTEN", "")
    zenoh = Settings.from_env().zenoh
    assert zenoh.enabled and zenoh.mode == "client" and zenoh.listen == []
    assert zenoh.connect == ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"]
    client = ZenohSettings(mode="client")
    assert client.listen == [] and client.connect == [DEFAULT_ENDPOINT]
    monkeypatch.setenv("HANDOVER_ZENOH_MODE", "mesh")
    with pytest.raises(SettingsError, match="HANDOVER_ZENOH_MODE: Input should be 'peer', 'client' or 'router'"):
        Settings.from_env()
    monkeypatch.setenv("HANDOVER_ZENOH_MODE", "peer")
    monkeypatch.setenv("HANDOVER_ZENOH_ENABLED", "perhaps")
    with pytest.raises(SettingsError, match="HANDOVER_ZENOH_ENABLED: Input should be a valid boolean"):
        Settings.from_env()


def test_torch_threads_default_to_the_cores_shared_among_the_workers(monkeypatch):
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: {0, 1, 2, 3})
    assert ComputeSettings(workers=2).intra_op_threads() == 2
    assert ComputeSettings(workers=3).intra_op_threads() == 1
    assert ComputeSettings(workers=8).intra_op_threads() == 1
    assert ComputeSettings(workers=2, torch_threads=3).intra_op_threads() == 3
