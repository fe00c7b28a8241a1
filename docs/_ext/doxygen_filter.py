"""Doxygen INPUT_FILTER: read the headers' ordinary comments as documentation.

The headers are commented in plain C/C++ style (``//`` and ``/* */``), not Doxygen's. This
filter rewrites a header on the fly, never on disk, so that Doxygen (and breathe) document
each declaration with the comment the header already gives it:

- the comment that opens a file becomes its ``@file`` description;
- a comment on its own line(s) in a namespace, class, struct or enum scope documents the
  declaration after it (``//`` -> ``///``, ``/*`` -> ``/**``);
- a comment after a member or enumerator documents that member (``///<``, ``/**<``);
- comments inside function bodies and initialisers stay plain (they are not API);
- in the C ABI an undocumented ``_f`` / ``_q`` function says which ``_d`` function it
  mirrors, and a field of a ``_f`` struct takes the comment of the same field of its ``_d``
  twin, so the reference has a line for every function and field.

Lines are never added or removed, so Doxygen's line numbers stay the header's.

Usage (Doxygen runs it): ``python3 doxygen_filter.py FILE`` prints the filtered text.
"""

from __future__ import annotations

import os
import re
import sys

_SCOPE_OPENER = re.compile(r"\b(namespace|class|struct|union|enum)\b[^;()]*$|\bextern\s*$")
_MARKERS = ("cffi:begin", "cffi:end")
_C_FUNC = re.compile(r"^(\s*)CS_API\s.*?\b(cs_\w+)_(f|q)\s*\(")
_VARIANT = {"f": "Single-precision (float) variant of {}_d().",
            "q": "Fixed-point variant of {}_d() (double interface; see the fixed-point note)."}


def _code_part(line: str) -> str:
    """The line without its comment (strings in headers hold no comment markers)."""
    return re.split(r"//|/\*", line, maxsplit=1)[0]


def _field_comments(lines: list[str]) -> dict[tuple[str, str], str]:
    """``(struct base name, field) -> trailing comment`` of every ``_d`` struct."""
    found: dict[tuple[str, str], str] = {}
    struct = None
    for line in lines:
        head = re.match(r"\s*typedef struct (cs_\w+)_d\s*\{", line)
        if head:
            struct = head.group(1)
            continue
        if struct and line.lstrip().startswith("}"):
            struct = None
            continue
        field = re.match(r"\s*[\w ]+?\b(\w+)(\[\d+\])?;\s*/\*(.*?)\*/\s*$", line)
        if struct and field:
            found[(struct, field.group(1))] = field.group(3).strip()
    return found


def filter_text(text: str, name: str) -> str:
    """Return ``text`` (the file ``name``) with Doxygen comments (the same number of lines)."""
    lines = text.split("\n")
    fields = _field_comments(lines)
    out: list[str] = []
    stack: list[bool] = []          # True: a scope (namespace, class, enum), False: a body
    pending = ""                    # code since the last ; { or } (decides what a { opens)
    in_block = False                # inside a /* */ comment that started on an earlier line
    header_done = False             # the file's opening comment is behind us
    prev_comment = False            # the previous line was (part of) a comment
    f_struct = None                 # inside `typedef struct cs_X_f {`: X
    for line in lines:
        stripped = line.strip()
        in_scope = all(stack)
        if in_block:
            out.append(line)
            if "*/" in line:
                in_block = False
            prev_comment = True
            continue
        if not header_done:
            # the file's opening comment: its description (`@file NAME` takes one word)
            if stripped.startswith("//") and not prev_comment:
                out.append(line.replace("//", f"/// @file {name}", 1))
                prev_comment = True
                continue
            if stripped.startswith("//"):
                out.append(line.replace("//", "///", 1))
                continue
            if stripped.startswith("/*") and not prev_comment:
                out.append(line.replace("/*", f"/** @file {name}", 1))
                in_block = "*/" not in stripped
                prev_comment = True
                header_done = not in_block
                continue
            header_done = True
        code = _code_part(line)
        comment = line[len(code):]
        if not code.strip():
            # a comment on its own line (or a blank / preprocessor line)
            if in_scope and comment.lstrip().startswith("//") and not comment.lstrip()[2:3] in "/!":
                line = code + comment.replace("//", "///", 1)
            elif (in_scope and comment.lstrip().startswith("/*")
                  and not comment.lstrip()[2:3] in "*!"
                  and not any(m in comment for m in _MARKERS)):
                line = code + comment.replace("/*", "/**", 1)
            in_block = comment.lstrip().startswith("/*") and "*/" not in comment
            prev_comment = bool(comment.strip())
            out.append(line)
            continue
        # code, maybe with a trailing comment
        head = re.match(r"\s*typedef struct (cs_\w+)_f\s*\{", line)
        if head:
            f_struct = head.group(1)
        elif f_struct and stripped.startswith("}"):
            f_struct = None
        elif f_struct and not comment:
            field = re.match(r"\s*[\w ]+?\b(\w+)(\[\d+\])?;\s*$", line)
            if field and (f_struct, field.group(1)) in fields:
                line = f"{line} /**< {fields[(f_struct, field.group(1))]} */"
        if comment and in_scope:
            body = comment.lstrip()
            if body.startswith("//") and body[2:3] not in "/!":
                comment = comment.replace("//", "///<", 1)
            elif body.startswith("/*") and body[2:3] not in "*!":
                comment = comment.replace("/*", "/**<", 1)
            line = code + comment
        variant = _C_FUNC.match(line)
        if variant and not prev_comment:
            doc = _VARIANT[variant.group(3)].format(variant.group(2))
            line = f"{variant.group(1)}/** {doc} */ {line.lstrip()}"
        if comment.lstrip().startswith("/*") and "*/" not in comment:
            in_block = True
        prev_comment = False
        out.append(line)
        # track scopes: what does each brace of this line open or close?
        if stripped.startswith("#"):
            continue
        for ch in re.sub(r"'[^']*'|\"[^\"]*\"", "", code):
            if ch == "{":
                stack.append(bool(_SCOPE_OPENER.search(pending.strip())))
                pending = ""
            elif ch == "}":
                if stack:
                    stack.pop()
                pending = ""
            elif ch == ";":
                pending = ""
            else:
                pending += ch
        pending += " "
    return "\n".join(out)


def main(argv: list[str]) -> int:
    """Print the filtered file named in ``argv[1]``."""
    with open(argv[1], encoding="utf-8") as handle:
        sys.stdout.write(filter_text(handle.read(), os.path.basename(argv[1])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
