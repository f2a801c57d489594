"""The bearer tokens of the HTTP settings: from HANDOVER_HTTP_AUTH_TOKENS and a tokens file, checked at start-up,
with errors that name the setting and where the bad token is, never the token."""

import pytest
from typer.testing import CliRunner

import service.http.app
from service.cli.main import app
from service.runtime.errors import SettingsError
from service.runtime.settings import HttpSettings, Settings

TOKEN, OTHER = "robot-token-0123456789", "second-token-abcdefghij"
runner = CliRunner()


@pytest.fixture(autouse=True)
def no_variables(monkeypatch):
    for name in Settings.env_names():
        monkeypatch.delenv(name, raising=False)


def test_authentication_is_off_by_default():
    assert Settings.from_env().http.tokens() == []


def test_tokens_come_from_the_variable_and_the_file_and_stay_secret(monkeypatch, tmp_path):
    path = tmp_path / "tokens"
    path.write_text(f"# the robots\n\n  {OTHER}  # the PR2\n# {TOKEN}x is retired\n")
    monkeypatch.setenv("HANDOVER_HTTP_AUTH_TOKENS", f" {TOKEN} ,")
    monkeypatch.setenv("HANDOVER_HTTP_AUTH_TOKENS_FILE", str(path))
    settings = Settings.from_env()
    assert settings.http.tokens() == [TOKEN, OTHER]
    assert TOKEN not in repr(settings) and TOKEN not in str(settings) and TOKEN not in settings.model_dump_json()


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("", r"the tokens file .*tokens lists no token"),
        ("# only a comment\n\n", r"the tokens file .*tokens lists no token"),
        (f"{TOKEN}\nshort\n", r"line 2 of the tokens file .*tokens: a token is at least 16 characters"),
        (f"{TOKEN} {OTHER}\n", r"line 1 of the tokens file .*tokens: a token is at least 16 characters"),
    ],
)
def test_a_bad_tokens_file_is_named(monkeypatch, tmp_path, text, problem):
    (tmp_path / "tokens").write_text(text)
    monkeypatch.setenv("HANDOVER_HTTP_AUTH_TOKENS_FILE", str(tmp_path / "tokens"))
    with pytest.raises(SettingsError, match=f"HANDOVER_HTTP_AUTH_TOKENS_FILE: .*{problem}") as raised:
        Settings.from_env()
    assert "short" not in str(raised.value) and OTHER not in str(raised.value)


def test_an_unreadable_tokens_file_is_named(monkeypatch, tmp_path):
    missing = tmp_path / "missing"
    with pytest.raises(SettingsError, match=r"HANDOVER_HTTP_AUTH_TOKENS_FILE: .*cannot read the tokens file .*missing"):
        Settings.from_env(http={"auth_tokens_file": missing})
    (tmp_path / "binary").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(SettingsError, match="is not UTF-8 text"):
        Settings.from_env(http={"auth_tokens_file": tmp_path / "binary"})
    with pytest.raises(SettingsError, match=r"cannot read the tokens file .*: Is a directory"):
        Settings.from_env(http={"auth_tokens_file": tmp_path})


@pytest.mark.parametrize(
    ("value", "problem"),
    [("", "the list names no token"), (" , ", "the list names no token"), (f"{TOKEN},short", "token 2 of the list")],
)
def test_a_bad_tokens_variable_is_named_without_its_value(monkeypatch, value, problem):
    monkeypatch.setenv("HANDOVER_HTTP_AUTH_TOKENS", value)
    with pytest.raises(SettingsError, match=f"HANDOVER_HTTP_AUTH_TOKENS: .*{problem}") as raised:
        Settings.from_env()
    assert TOKEN not in str(raised.value)


def test_settings_in_code_take_tokens_too():
    assert HttpSettings(auth_tokens=f"{TOKEN},{OTHER}").tokens() == [TOKEN, OTHER]


def test_serve_takes_a_tokens_file_and_names_a_bad_one(monkeypatch, tmp_path):
    served: list[Settings] = []
    monkeypatch.setattr(service.http.app, "serve", lambda settings, *companions: served.append(settings))
    (tmp_path / "tokens").write_text(f"{TOKEN}\n")
    result = runner.invoke(app, ["serve", "--auth-tokens-file", str(tmp_path / "tokens")])
    assert result.exit_code == 0 and served[0].http.tokens() == [TOKEN]
    assert 'authorization: Bearer $TOKEN"' in result.output and TOKEN not in result.output
    result = runner.invoke(app, ["serve", "--auth-tokens-file", str(tmp_path / "missing")])
    assert result.exit_code == 2 and "HANDOVER_HTTP_AUTH_TOKENS_FILE: " in result.output
    assert "cannot read the tokens file" in result.output and len(served) == 1
