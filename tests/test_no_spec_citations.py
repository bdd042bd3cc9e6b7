"""The project cites its own sources (the thesis, the paper, docs/), never an outside design document.

Checked: comments and strings of every Python file under ``src/uavtrack``, ``tests`` and ``benchmarks`` (only
COMMENT and STRING tokens, so identifiers such as ``to_spec`` or ``importlib.util.spec_from_file_location`` are
fine), the Markdown of ``README.md`` and ``docs/``, and the help texts of the command line.
"""

from __future__ import annotations

import io
import re
import tokenize
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from uavtrack.cli import app

ROOT = Path(__file__).resolve().parents[1]
THIS_FILE = Path(__file__).resolve()
EXCLUDED = {THIS_FILE, (ROOT / "tests" / "golden" / "outputs.json").resolve()}

_DOCUMENT_NAMES = ("attitude-estimation", "baselines", "fixed-wing-model", "flight-simulation", "quadrotor",
                   "robustness", "trackers", "architecture")
_DOCUMENT = re.compile(r"(?<![\w-])(?:" + "|".join(re.escape(n) for n in _DOCUMENT_NAMES) + r")\.md\b")
_OWN_PAGE_PREFIXES = ("docs/", "docs/theory/")
_RELATIVE_LINK_PREFIXES = ("](", "](../")  # a link between our pages, inside docs/ (e.g. to docs/architecture.md)
_TEXT_TOKENS = {tokenize.COMMENT, tokenize.STRING} | ({tokenize.FSTRING_MIDDLE} if hasattr(tokenize, "FSTRING_MIDDLE")
                                                        else set())
_ALWAYS = re.compile(r"provenance\.md|shared/spec|§", re.IGNORECASE)
_WORD = re.compile(r"\bspec(?:s|ification)?\b", re.IGNORECASE)
# where the word is code, not prose: inline literals (``x`` or `x`) and numpydoc parameter headers (``spec : T``)
_CODE_SPAN = re.compile(r"``[^`]*``|`[^`]*`|^\s*\w+(?:\s*,\s*\w+)*\s+:(?=\s)")
_IDENTIFIERS = re.compile(r"\s*\w+(?:\s*,\s*\w+)*\s*")  # a string such as pytest's argnames "spec, error"
_FIELD = re.compile(r"(?<!\{)\{(?!\{)[^{}]*\}")  # a replacement field of an f-string (Python < 3.12)


def citations(text: str, *, relative_links: bool = False) -> list[str]:
    """The citations of the outside design documents in ``text``: each matched piece, in order.

    A file name counts unless ``docs/`` or ``docs/theory/`` precedes it (our own pages), or, with
    ``relative_links`` (a page under docs/), it is the target of a relative Markdown link. The word
    counts in prose only, not in an inline code literal or a numpydoc parameter header.
    """
    allowed = _OWN_PAGE_PREFIXES + (_RELATIVE_LINK_PREFIXES if relative_links else ())
    found = [(m.start(), m.group(0)) for m in _ALWAYS.finditer(text)]
    prose = _CODE_SPAN.sub(lambda m: " " * len(m.group(0)), text)
    found += [(m.start(), m.group(0)) for m in _WORD.finditer(prose)]
    found += [(m.start(), m.group(0)) for m in _DOCUMENT.finditer(text) if not text[:m.start()].endswith(allowed)]
    return [piece for _, piece in sorted(found)]


def _python_files() -> Iterator[Path]:
    for folder in ("src/uavtrack", "tests", "benchmarks"):
        yield from sorted((ROOT / folder).rglob("*.py"))


def _markdown_files() -> Iterator[Path]:
    yield ROOT / "README.md"
    yield from sorted((ROOT / "docs").rglob("*.md"))


def _python_hits(path: Path) -> list[str]:
    source = path.read_text(encoding="utf-8")
    hits = []
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type not in _TEXT_TOKENS:
            continue
        text = token.string
        if token.type == tokenize.STRING:
            prefix = text[:len(text) - len(text.lstrip("rRbBuUfF"))]
            body = text[len(prefix):].strip("'\"")
            if _IDENTIFIERS.fullmatch(body):
                continue
            if "f" in prefix.lower():
                text = _FIELD.sub("{}", text)
        for offset, line in enumerate(text.splitlines()):
            pieces = citations(line)
            if pieces:
                hits.append(f"{path.relative_to(ROOT)}:{token.start[0] + offset}: {', '.join(pieces)}: "
                            f"{line.strip()[:160]}")
    return hits


def _markdown_hits(path: Path) -> list[str]:
    hits = []
    in_docs = path.resolve().is_relative_to((ROOT / "docs").resolve())
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        pieces = citations(line, relative_links=in_docs)
        if pieces:
            hits.append(f"{path.relative_to(ROOT)}:{number}: {', '.join(pieces)}: {line.strip()[:160]}")
    return hits


def test_the_patterns_catch_citations_and_spare_our_own_pages() -> None:
    assert citations("see robustness.md §2.1 and the attitude spec") == ["robustness.md", "§", "spec"]
    assert citations("`../shared/spec/trackers.md`, provenance.md, the Specification") == [
        "shared/spec", "trackers.md", "provenance.md", "Specification"]
    assert citations("docs/architecture.md, docs/theory/robustness-campaign.md, docs/theory/lq-tracker.md") == []
    assert citations("to_spec(), spec_from_file_location, ChunkSpec, specific force, inspect") == []
    assert citations("[layers](architecture.md), [layers](../architecture.md)", relative_links=True) == []
    assert citations("[layers](architecture.md)") == ["architecture.md"]
    assert citations("``chunk_fn(spec, config)``, `spec`") == []
    assert citations("    spec : ChunkSpec") == []
    assert citations("the ``robustness.md`` §2") == ["robustness.md", "§"]


def test_sources_and_pages_cite_no_outside_design_document() -> None:
    hits = []
    for path in _python_files():
        if path.resolve() not in EXCLUDED:
            hits += _python_hits(path)
    for path in _markdown_files():
        if path.is_file() and path.resolve() not in EXCLUDED:
            hits += _markdown_hits(path)
    assert not hits, f"{len(hits)} citations of an outside design document:\n" + "\n".join(hits)


def _command_paths(command: Any, prefix: tuple[str, ...] = ()) -> Iterator[tuple[str, ...]]:
    """Every command and group below ``command`` (typer's click objects: a group has ``commands``)."""
    yield prefix
    for name, sub in sorted(getattr(command, "commands", {}).items()):
        yield from _command_paths(sub, (*prefix, name))


def _command(path: tuple[str, ...]) -> Any:
    command: Any = typer.main.get_command(app)
    for name in path:
        command = command.commands[name]
    return command


COMMANDS = list(_command_paths(typer.main.get_command(app)))


@pytest.mark.parametrize("path", COMMANDS, ids=[" ".join(p) or "uavtrack" for p in COMMANDS])
def test_the_help_texts_cite_no_outside_design_document(path: tuple[str, ...]) -> None:
    result = CliRunner().invoke(app, [*path, "--help"], env={"COLUMNS": "240", "TERMINAL_WIDTH": "240"})
    assert result.exit_code == 0, result.output
    shown = [f"shown: {line.strip()}" for line in result.output.splitlines() if citations(line)]
    # the texts as written too: the rendered help may wrap a phrase over two lines
    command = _command(path)
    texts = [command.help or "", command.short_help or "", command.epilog or ""]
    texts += [getattr(param, "help", None) or "" for param in command.params]
    written = [f"written: {' '.join(text.split())}" for text in texts if citations(" ".join(text.split()))]
    assert not shown + written, f"uavtrack {' '.join(path)} --help:\n" + "\n".join(shown + written)
