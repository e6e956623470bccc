"""An external gripper plugin appears once its wheel is installed, and not before.

Builds the kinflow-core and kinflow-gripper-leap wheels, installs them into a fresh virtual
environment (dependency versions pinned to ``uv.lock`` so that uv's cache serves them), and asks
that environment which grippers it sees.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
UV = shutil.which("uv")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(UV is None, reason="uv not found on PATH (needed to build wheels and create a venv)"),
]

_LIST_BY_API = "from kinflow.core import registry; print(registry.names())"
_HAS_CLI = "import importlib.util, sys; sys.exit(0 if importlib.util.find_spec('kinflow.core.cli') else 1)"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    for var in ("VIRTUAL_ENV", "KINFLOW_PLUGINS", "PYTHONPATH"):
        env.pop(var, None)
    env["COLUMNS"] = "200"  # rich tables: no wrapped or elided cells
    return env


def _run(*args, **kw) -> subprocess.CompletedProcess:
    cmd = [str(a) for a in args]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=600, **kw)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def _wheel(package: str, out: Path) -> Path:
    _run(UV, "build", "--package", package, "--wheel", "-o", out, cwd=REPO)
    wheels = sorted(out.glob(f"{package.replace('-', '_')}-*.whl"))
    assert len(wheels) == 1, f"expected one {package} wheel in {out}, found {wheels}"
    return wheels[0]


def _grippers(python: Path) -> str:
    """What the environment lists: ``kinflow grippers list`` once the CLI exists, else the API."""
    has_cli = subprocess.run([str(python), "-c", _HAS_CLI], env=_env()).returncode == 0
    if has_cli:
        return _run(python.parent / "kinflow", "grippers", "list").stdout
    return _run(python, "-c", _LIST_BY_API).stdout


def _lists_leap(output: str) -> bool:
    """'leap' as a name of its own (a table cell or list item), not inside 'kinflow-gripper-leap'."""
    return re.search(r"(?:^|[\s'\"|\u2502\u2503])leap(?:$|[\s'\"|\u2502\u2503])", output, re.M) is not None


def test_leap_appears_only_after_installing_its_wheel(tmp_path):
    dist = tmp_path / "dist"
    core = _wheel("kinflow-core", dist)
    leap = _wheel("kinflow-gripper-leap", dist)

    venv = tmp_path / "venv"
    _run(UV, "venv", "-q", "--python", sys.executable, venv)
    python = venv / "bin" / "python"
    pins = tmp_path / "constraints.txt"
    export = [UV, "export", "--frozen", "--package", "kinflow-core", "--no-emit-workspace",
              "--no-hashes", "--no-dev", "--format", "requirements-txt", "-o", str(pins)]
    lock = subprocess.run(export, cwd=REPO, capture_output=True, text=True, env=_env())
    constraints = ["-c", pins] if lock.returncode == 0 else []
    install = [UV, "pip", "install", "-q", "--python", python, *constraints]

    _run(*install, core)
    before = _grippers(python)
    assert not _lists_leap(before), f"'leap' listed before its plugin was installed:\n{before}"

    _run(*install, core, leap)
    after = _grippers(python)
    assert _lists_leap(after), f"'leap' not listed after installing {leap.name}:\n{after}"
    n = _run(python, "-c", "from kinflow.core import registry; print(registry.get('leap').n_dofs)")
    n = n.stdout.strip()
    assert n == "16", f"the installed leap spec (URDF + YAML from the wheel) has {n} DoFs, expected 16"
