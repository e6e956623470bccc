"""A tiny two-finger gripper written to a temp folder, for spec and registry tests."""

from __future__ import annotations

import types
from pathlib import Path

import pytest
import yaml

URDF = """<?xml version="1.0"?>
<robot name="two_finger">
  <link name="palm"><collision><geometry><box size="0.04 0.1 0.02"/></geometry></collision></link>
  <link name="left"><collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.005" length="0.04"/></geometry></collision></link>
  <link name="right"><collision><geometry><sphere radius="0.01"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="j_left" type="prismatic"><parent link="palm"/><child link="left"/>
    <origin xyz="0 0.02 0.03"/><axis xyz="0 1 0"/><limit lower="0" upper="0.03" effort="10" velocity="1"/></joint>
  <joint name="j_right" type="prismatic"><parent link="palm"/><child link="right"/>
    <origin xyz="0 -0.02 0.03"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.03" effort="10" velocity="1"/>
    <mimic joint="j_left" multiplier="1" offset="0"/></joint>
  <joint name="j_tip" type="fixed"><parent link="left"/><child link="tip"/><origin xyz="0 0 0.04"/></joint>
</robot>
"""

SPEC = dict(
    name="twofinger",
    version="0.1.0",
    urdf="g.urdf",
    base_link="palm",
    dofs=[{"name": "j_left"}],
    contacts=[{"link": "tip", "point": [0, 0, 0], "normal": [0, -2, 0]}],
    motion={"open": {"j_left": 0.03}, "closed": {"j_left": 0.0}, "close_steps": 100},
)


def write(tmp_path: Path, spec: dict | None = None, urdf: str = URDF) -> Path:
    (tmp_path / "g.urdf").write_text(urdf)
    p = tmp_path / "g.yaml"
    p.write_text(yaml.safe_dump(SPEC if spec is None else spec))
    return p



@pytest.fixture
def tiny():
    """Namespace with the tiny gripper's URDF, spec dict and ``write(tmp_path, spec, urdf)``."""
    return types.SimpleNamespace(URDF=URDF, SPEC=SPEC, write=write)
