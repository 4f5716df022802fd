"""The ``handeye`` command line: the root command and its command table.

Exit codes: 0 success; 1 the work failed; 2 bad input (a usage error, a scene
file, an image or a table that cannot be used). Errors are one line on
stderr naming what is wrong and where, never a traceback. The commands live
one group a module: :mod:`~handeye.cli.scenes` (scenes and the eye),
:mod:`~handeye.cli.programs`, :mod:`~handeye.cli.studies` and
:mod:`~handeye.cli.rig`; :mod:`~handeye.cli.common` holds what they share.
"""

from __future__ import annotations

import sys

import typer
import typer.core

from handeye.cli import programs, rig, scenes, studies
from handeye.cli.common import err, fail


class _Commands(typer.core.TyperGroup):
    """The root command: an empty argument (``--out ""``, ``--out=``) is refused before any command runs. Every value
    the commands take is a name, a number or a path, and an empty path would be taken for the working folder."""

    def parse_args(self, ctx, args):
        for i, arg in enumerate(args):
            if arg == "" or (arg.startswith("--") and arg.endswith("=")):
                where = arg[:-1] if arg else f"argument {i + 1} (after {args[i - 1]})" if i else "argument 1"
                raise fail(f"{where}: is empty; give a value (no option or argument takes an empty one, and an empty path would be the working folder)")
        return super().parse_args(ctx, args)


# rich_markup_mode=None: help texts are plain text, so that units in brackets ("[px]", "[s]") are shown, not taken for markup
app = typer.Typer(cls=_Commands, add_completion=False, no_args_is_help=True, rich_markup_mode=None, help="Hand-eye learning by genetic programming (Chongstitvatana and Polvichai).")
app.add_typer(scenes.scene_app, name="scene")
app.add_typer(rig.rig_app, name="rig")
app.add_typer(scenes.figure_app, name="figure")
for group in (scenes, programs, studies):
    app.add_typer(group.commands)


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        err.print("interrupted")
        sys.exit(130)
