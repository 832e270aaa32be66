"""The ``armlab`` command line (typer); :func:`main` is the console-script entry point."""

from armlab.cli.app import app, main

__all__ = ["app", "main"]
