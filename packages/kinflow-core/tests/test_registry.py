"""Plugin discovery: broken plugins are reported and skipped, duplicates are an error."""

from __future__ import annotations

import importlib.metadata as md
import sys
import textwrap
import types
import warnings

import pytest

from kinflow.core import GripperRegistry, PluginWarning, RegistryError, hookimpl



def _module(name: str, fn=None, source: str | None = None):
    mod = types.ModuleType(name)
    if source is not None:
        exec(textwrap.dedent(source), mod.__dict__)
    if fn is not None:
        mod.kinflow_grippers = hookimpl(fn)
    sys.modules[name] = mod
    return mod


def ep(name, module):
    return md.EntryPoint(name=name, value=module, group="kinflow.grippers")


@pytest.fixture
def spec_path(tmp_path, tiny):
    return tiny.write(tmp_path)


def test_discovers_and_gets(spec_path):
    _module("kf_test_good", lambda: [spec_path])
    reg = GripperRegistry([ep("good", "kf_test_good")])
    assert reg.names() == ["twofinger"]
    assert reg.get("twofinger").n_dofs == 1
    assert reg.provider("twofinger").entry_point == "good"


def test_unknown_name_lists_available(spec_path):
    _module("kf_test_good2", lambda: [spec_path])
    reg = GripperRegistry([ep("good", "kf_test_good2")])
    with pytest.raises(RegistryError, match=r"unknown gripper 'twofingr'; available: twofinger"):
        reg.get("twofingr")


def test_import_error_is_reported_and_skipped(spec_path):
    _module("kf_test_good3", lambda: [spec_path])
    reg = GripperRegistry([ep("broken", "kf_test_does_not_exist"), ep("good", "kf_test_good3")])
    with pytest.warns(PluginWarning, match=r"kf_test_does_not_exist.*ModuleNotFoundError"):
        assert reg.names() == ["twofinger"]
    (fail,) = reg.failures()
    assert "ModuleNotFoundError" in fail.reason and fail.provider.entry_point == "broken"


def test_invalid_spec_is_reported_and_skipped(tmp_path, spec_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nversion: '1'\nurdf: g.urdf\nbase_link: nowhere\ndofs: []\nmotion: {open: {}, closed: {}, close_steps: 0}\n")
    _module("kf_test_mixed", lambda: [bad, spec_path])
    reg = GripperRegistry([ep("mixed", "kf_test_mixed")])
    with pytest.warns(PluginWarning, match=r"bad\.yaml: field 'base_link': unknown link 'nowhere'"):
        assert reg.names() == ["twofinger"]


def test_hook_raising_is_reported(spec_path):
    def boom():
        raise RuntimeError("URDF server unreachable")

    _module("kf_test_boom", boom)
    reg = GripperRegistry([ep("boom", "kf_test_boom")])
    with pytest.warns(PluginWarning, match="RuntimeError: URDF server unreachable"):
        assert reg.names() == []


def test_module_without_hook_is_reported():
    _module("kf_test_nohook")
    reg = GripperRegistry([ep("nohook", "kf_test_nohook")])
    with pytest.warns(PluginWarning, match="implements no 'kinflow_grippers' hook"):
        assert reg.names() == []


def test_duplicate_names_name_both(spec_path):
    _module("kf_test_a", lambda: [spec_path])
    _module("kf_test_b", lambda: [spec_path])
    reg = GripperRegistry([ep("a", "kf_test_a"), ep("b", "kf_test_b")])
    with pytest.raises(RegistryError, match=r"provided twice: by kf_test_a .*'a'.* and by kf_test_b .*'b'"):
        reg.names()


def test_allowlist(spec_path, monkeypatch):
    _module("kf_test_c", lambda: [spec_path])
    _module("kf_test_d", lambda: [spec_path])
    monkeypatch.setenv("KINFLOW_PLUGINS", "d")
    reg = GripperRegistry([ep("c", "kf_test_c"), ep("d", "kf_test_d")])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert reg.names() == ["twofinger"]
    assert reg.provider("twofinger").entry_point == "d"
