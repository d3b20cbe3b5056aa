"""btfleet's shared vocabulary: messages, keys, codec, transport and logging.

Robots, stations and the world import ``protocol`` and never each other.
``protocol`` imports nothing else of btfleet.
"""

from . import keys
from .codec import ProtocolError, decode, encode, to_json, to_jsonable
from .keys import Keys, Topic
from .messages import MESSAGES, SCHEMA_MAJOR, SCHEMA_MINOR

__all__ = [
    "MESSAGES",
    "SCHEMA_MAJOR",
    "SCHEMA_MINOR",
    "Keys",
    "ProtocolError",
    "Topic",
    "decode",
    "encode",
    "keys",
    "to_json",
    "to_jsonable",
]
