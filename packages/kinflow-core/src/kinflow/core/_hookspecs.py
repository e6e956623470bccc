"""pluggy hook specifications. Built-in and external plugins implement the same hooks."""

from __future__ import annotations

import pluggy

PROJECT = "kinflow"
GRIPPER_GROUP = "kinflow.grippers"
COMMAND_GROUP = "kinflow.commands"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


class GripperHooks:
    @hookspec
    def kinflow_grippers(self):
        """Return the grippers this plugin provides: a list of ``GripperSpec`` (or spec file paths)."""


class CommandHooks:
    @hookspec
    def kinflow_commands(self, app):
        """Add sub-commands to the ``kinflow`` typer app."""
