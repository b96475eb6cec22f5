"""User-facing errors: anything raised as UserError is printed by the CLI as one line, exit code 2."""

from __future__ import annotations


class UserError(Exception):
    """A mistake the user can fix (bad name, bad number, missing file). The message is one line."""

    def __init__(self, message: str) -> None:
        # Keep the message to one line so the CLI never prints a multi-line wall of text.
        super().__init__(" ".join(str(message).split()))
