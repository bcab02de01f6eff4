"""Settings: defaults, environment variables, overrides, and the exposed-bind rule."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from app.settings import Settings, is_loopback, load_settings


def test_defaults_bind_loopback_on_one_port_without_tls() -> None:
    settings = Settings()
    assert (settings.host, settings.port) == ("127.0.0.1", 8080)
    assert settings.table == "default"
    assert not settings.tls and settings.allowed_hosts == ()
    assert settings.max_running_jobs == 1


def test_environment_variables_set_every_field(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("EMMA_PORT", "9001")
    monkeypatch.setenv("EMMA_TABLE", "coarse")
    monkeypatch.setenv("EMMA_DATA", str(tmp_path))
    monkeypatch.setenv("EMMA_ALLOWED_HOSTS", "station.plant, Backup.Plant")
    monkeypatch.setenv("EMMA_MAX_GRID_NODES", "100")
    monkeypatch.setenv("EMMA_MAX_RUNNING_JOBS", "2")
    settings = load_settings()
    assert (settings.port, settings.table) == (9001, "coarse")
    assert settings.data == tmp_path
    assert settings.allowed_hosts == ("station.plant", "backup.plant")
    assert (settings.max_grid_nodes, settings.max_running_jobs) == (100, 2)


def test_overrides_win_over_the_environment_and_none_is_ignored(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("EMMA_PORT", "9001")
    assert load_settings(port=7000).port == 7000
    assert load_settings(port=None).port == 9001


def test_settings_are_frozen() -> None:
    settings = Settings()
    with pytest.raises(ValidationError):
        settings.port = 1  # type: ignore[misc]


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.4", "::", "example.org"])
def test_non_loopback_bind_without_tls_is_refused(host: str) -> None:
    with pytest.raises(ValidationError, match="needs TLS"):
        Settings(host=host)


def test_non_loopback_bind_with_tls_or_the_insecure_flag_is_allowed(tmp_path: Path) -> None:
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    cert.write_text("x")
    key.write_text("x")
    assert Settings(host="0.0.0.0", tls_cert=cert, tls_key=key).tls
    assert Settings(host="0.0.0.0", insecure_http=True).host == "0.0.0.0"
    with pytest.raises(ValidationError, match="both"):
        Settings(tls_cert=cert)
    with pytest.raises(ValidationError, match="does not exist"):
        Settings(tls_cert=cert, tls_key=tmp_path / "missing.pem")


@pytest.mark.parametrize(
    ("host", "loopback"),
    [("127.0.0.1", True), ("localhost", True), ("::1", True), ("127.0.0.2", True),
     ("0.0.0.0", False), ("10.0.0.1", False), ("host.lan", False)],
)  # fmt: skip
def test_is_loopback(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback


def test_bad_values_are_refused_with_the_field_name() -> None:
    with pytest.raises(ValidationError, match="port"):
        Settings(port=70000)
    with pytest.raises(ValidationError, match="max_running_jobs"):
        Settings(max_running_jobs=0)
    with pytest.raises(ValidationError, match="operator_timeout_s"):
        Settings(operator_timeout_s=0.05)
