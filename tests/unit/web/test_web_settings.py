"""The UI's own settings: no token of its own, read-only viewing switchable."""

import subprocess
import sys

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


def test_the_ui_server_yields_the_cpu_by_default(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert parse_args([]).nice == 10
    assert parse_args(["--nice", "0"]).nice == 0
    monkeypatch.setenv("WEB_NICE", "5")
    assert parse_args([]).nice == 5
    with pytest.raises(SystemExit):
        parse_args(["--nice", "-5"])  # raising its own priority is not its call


def test_yielding_lowers_the_priority_of_the_process() -> None:
    code = (
        "import os; from web.__main__ import yield_cpu; "
        "before = os.getpriority(os.PRIO_PROCESS, 0); yield_cpu(3); "
        "print(os.getpriority(os.PRIO_PROCESS, 0) - before)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == "3"
