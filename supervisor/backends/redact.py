"""Keeps credentials out of logs: the Spot SDK logs auth requests and replies at DEBUG level."""

from __future__ import annotations

import logging


class RedactCredentials(logging.Filter):
    """Blanks the password and token of auth requests/replies the SDK logs at DEBUG level."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple):
            record.args = tuple(_redacted(a) for a in record.args)
        return True


def _redacted(arg):
    fields = getattr(getattr(arg, "DESCRIPTOR", None), "fields_by_name", {})
    if "password" in fields or "token" in fields:
        copy = type(arg)()
        copy.CopyFrom(arg)
        for name in ("password", "token"):
            if name in fields and getattr(copy, name):
                setattr(copy, name, "<redacted>")
        return copy
    return arg
