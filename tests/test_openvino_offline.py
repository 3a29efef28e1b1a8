"""OpenVINO's telemetry off unless the environment says otherwise."""

import os

import pytest

from roadside.openvino_offline import OPTOUT_VARIABLE, setup


def test_setup_opts_out_where_nothing_is_set(monkeypatch):
    monkeypatch.delenv(OPTOUT_VARIABLE, raising=False)
    setup()
    assert os.environ[OPTOUT_VARIABLE] == "1"


def test_an_explicit_choice_stands(monkeypatch):
    monkeypatch.setenv(OPTOUT_VARIABLE, "0")
    setup()
    assert os.environ[OPTOUT_VARIABLE] == "0"


def test_the_library_then_sends_nothing_even_when_forced(monkeypatch):
    main = pytest.importorskip("openvino_telemetry.main")
    monkeypatch.delenv(OPTOUT_VARIABLE, raising=False)
    setup()
    telemetry = main.Telemetry(app_name="roadside-test", app_version="0", tid="G-TEST", backend="ga4",
                               enable_opt_in_dialog=False)
    assert not telemetry._send_allowed(force_send=True)
