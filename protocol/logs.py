"""One logging set-up for every process: one line per event, naming the process.

``setup_logging("robot r3", "INFO", json_lines=False)`` gives
``12:00:01.234 INFO robot r3: won s1-0002`` or, with ``json_lines``, one JSON
object per line for machines.
"""

from __future__ import annotations

import json
import logging
import sys
import time

LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")


class _JsonFormatter(logging.Formatter):
    def __init__(self, process: str) -> None:
        super().__init__()
        self.process = process

    def format(self, record: logging.LogRecord) -> str:
        line = {
            "ts": round(record.created, 3),
            "level": record.levelname,
            "process": self.process,
            "logger": record.name,
            "msg": record.getMessage(),
        }
        if record.exc_info:
            line["exc"] = self.formatException(record.exc_info)
        return json.dumps(line, default=str)


def setup_logging(process: str, level: str = "INFO", json_lines: bool = False, stream=None) -> None:
    """Configure the root logger for this process; safe to call again (it replaces the handler)."""
    level = level.upper()
    if level not in LEVELS:
        raise ValueError(f"unknown log level {level!r}: use one of {', '.join(LEVELS)}")
    handler = logging.StreamHandler(stream or sys.stderr)
    if json_lines:
        handler.setFormatter(_JsonFormatter(process))
    else:
        fmt = logging.Formatter(f"%(asctime)s.%(msecs)03d %(levelname)s {process}: %(message)s", "%H:%M:%S")
        fmt.converter = time.gmtime
        handler.setFormatter(fmt)
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level)
