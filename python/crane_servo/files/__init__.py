"""User files: crane, scenario, sweep and board-profile documents in TOML (or JSON).

:mod:`.document` reads a file and checks its fields with errors that name the file, the field
and the rule broken; each file kind has its own module on top of it.
"""

from .document import Document, FileError, read_document

__all__ = ["Document", "FileError", "read_document"]
