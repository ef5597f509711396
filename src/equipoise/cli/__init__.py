"""The ``equipoise`` command line (typer + rich).

User errors (a bad file, an unknown case, an invalid option) print a clear
message and exit with status 2, without a traceback; failed runs exit 1.
The root app and its registrations are in :mod:`.app`.
"""

from equipoise.cli.app import app, main

__all__ = ["app", "main"]
