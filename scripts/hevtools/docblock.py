"""Replacing a generated block of a Markdown document: the text between a begin and an end
marker line, which the prose around it keeps its place around."""
from __future__ import annotations

import pathlib


def replace_block(text: str, begin: str, end: str, body: str, where: str = "the document") -> str:
    """`text` with what lies between `begin` and `end` replaced by `body` (on lines of its own).
    A missing marker is a ValueError naming `where` and the markers."""
    if begin not in text or end not in text:
        raise ValueError(f"{where} has no block {begin} ... {end}")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body}\n{end}{tail}"


def write_block(path: pathlib.Path, begin: str, end: str, body: str) -> None:
    """Replaces the block of the file at `path` (see `replace_block`)."""
    path.write_text(replace_block(path.read_text(), begin, end, body, str(path)))
