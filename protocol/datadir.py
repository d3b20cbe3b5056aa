"""Where a fleet's processes keep their databases unless told: one data directory per fleet.

``$BTFLEET_DATA_DIR/<fleet>/`` when that variable is set, else ``$XDG_DATA_HOME/btfleet/<fleet>/``, else
``~/.local/share/btfleet/<fleet>/`` (the XDG default), so nothing lands in the directory a command was run
from. An explicit path (``--db``, ``--cid-db``, a fleet file's or ``btfleet run``'s) always wins. Only the
path is computed here: a process creates the directory when it opens its database, once its inputs were
checked and its router reached.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from .keys import check_name


def fleet_data_dir(fleet: str, env: Mapping[str, str] | None = None) -> Path:
    """The data directory of ``fleet`` (not created); a bad fleet name raises ``KeyGrammarError``."""
    env = os.environ if env is None else env
    check_name("fleet name", fleet)
    if env.get("BTFLEET_DATA_DIR"):
        base = Path(env["BTFLEET_DATA_DIR"]).expanduser()
    elif env.get("XDG_DATA_HOME"):
        base = Path(env["XDG_DATA_HOME"]).expanduser() / "btfleet"
    else:
        base = Path.home() / ".local" / "share" / "btfleet"
    return base / fleet


def station_db(fleet: str, station: str, env: Mapping[str, str] | None = None) -> Path:
    """A station's database unless ``--db`` names one."""
    return fleet_data_dir(fleet, env) / f"station-{station}.db"


def robot_cid_db(fleet: str, robot: str, env: Mapping[str, str] | None = None) -> Path:
    """A robot's CID database unless ``--cid-db`` names one."""
    return fleet_data_dir(fleet, env) / f"robot-{robot}.cid.db"
