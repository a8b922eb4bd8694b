"""The UI's own settings: no token of its own, read-only viewing switchable."""

import pytest

from web.__main__ import parse_args
from web.settings import WebSettings


def test_the_ui_has_no_token_setting() -> None:
    assert "api_token" not in WebSettings.model_fields
    with pytest.raises(SystemExit):
        parse_args(["--api-token", "secret-token"])


def test_viewing_without_login_is_the_default_and_can_be_switched_off(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert parse_args([]).view_requires_login is False
    assert parse_args(["--view-requires-login"]).view_requires_login is True
    monkeypatch.setenv("WEB_VIEW_REQUIRES_LOGIN", "true")
    assert parse_args([]).view_requires_login is True
