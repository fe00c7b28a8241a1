"""User files: crane, scenario, sweep and board-profile documents in TOML (or JSON).

:mod:`.document` reads a file and checks its fields with errors that name the file, the field
and the rule broken; each file kind has its own module on top of it: :mod:`.crane` (the crane's
model and design choices), :mod:`.scenario` (initial state, moves, plant differences, what to
record) and :mod:`.writers` (writing both with ``tomli-w``).
"""

from .crane import CraneFile, load_crane
from .document import Document, FileError, read_document
from .scenario import ExcitationMove, ScenarioFile, ServoMove, load_scenario
from .writers import write_crane, write_scenario

__all__ = ["Document", "FileError", "read_document", "CraneFile", "load_crane",
           "ScenarioFile", "ServoMove", "ExcitationMove", "load_scenario", "write_crane",
           "write_scenario"]
