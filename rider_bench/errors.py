"""User-facing errors: the CLI prints ``error: <message>`` on one line and exits with code 2."""

from __future__ import annotations


class UserError(Exception):
    """A mistake the user can fix (bad name, missing file, bad option). Its str is one line."""
