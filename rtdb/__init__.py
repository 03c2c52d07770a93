"""The real-time database (RtDB) in shared memory, after the CAMBADA team's (thesis 3.4).

``RtDB.open(load_schema(path), agent)`` attaches a process to its robot's database; ``put``
writes its own records, ``get(agent, record)`` reads anyone's with its age. Of the other
packages it imports only the ground floor, ``common``.
"""

from rtdb.db import RtDB, Value
from rtdb.errors import RtdbError
from rtdb.schema import Record, Schema, load_schema, parse_schema, team_schema_path

__all__ = [
    "Record",
    "RtDB",
    "RtdbError",
    "Schema",
    "Value",
    "load_schema",
    "parse_schema",
    "team_schema_path",
]
