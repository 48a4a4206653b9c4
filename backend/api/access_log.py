"""The access log without credentials: replay links' tokens are cut out of the paths."""

from __future__ import annotations

import logging
import re

ACCESS_LOGGER = "uvicorn.access"
_REPLAY_TOKEN = re.compile(r"/replay/[^/?\s]+")


class RedactReplayTokens(logging.Filter):
    """Log `/replay/<token>` instead of the link's token, which opens the page while valid."""

    def filter(self, record: logging.LogRecord) -> bool:
        """Rewrite the record's arguments; never drops a record."""
        if isinstance(record.args, tuple):
            record.args = tuple(
                _REPLAY_TOKEN.sub("/replay/<token>", a) if isinstance(a, str) else a
                for a in record.args
            )
        return True


def redact_access_log() -> None:
    """Install the filter on uvicorn's access logger (once per process)."""
    logger = logging.getLogger(ACCESS_LOGGER)
    if not any(isinstance(f, RedactReplayTokens) for f in logger.filters):
        logger.addFilter(RedactReplayTokens())
