"""The ``jumpctl`` command line (one module per command family)."""

from jumpctl.cli.main import build_parser, main

__all__ = ["main", "build_parser"]
