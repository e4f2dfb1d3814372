"""Structured logs: one JSON object a line on stdout, for the log collector of the host."""

import json
import logging
from datetime import UTC, datetime


class JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        entry = {
            "time": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
        }
        for key in ("status_code", "request"):
            value = getattr(record, key, None)
            if value is not None:
                entry[key] = value if isinstance(value, int) else str(value)
        if record.exc_info:
            entry["exception"] = self.formatException(record.exc_info)
        return json.dumps(entry, ensure_ascii=False)


LOGGING = {
    "version": 1,
    "disable_existing_loggers": False,
    "formatters": {"json": {"()": "config.logging.JsonFormatter"}},
    "handlers": {"stdout": {"class": "logging.StreamHandler", "stream": "ext://sys.stdout", "formatter": "json"}},
    "root": {"handlers": ["stdout"], "level": "INFO"},
    # the signature libraries narrate a hostile file at length: their errors only (the checks themselves run
    # in a child that logs nothing, common/confined.py)
    "loggers": {"django.db.backends": {"level": "WARNING"}, "pyhanko": {"level": "ERROR"},
                "pyhanko_certvalidator": {"level": "ERROR"}, "signxml": {"level": "ERROR"}},
}
