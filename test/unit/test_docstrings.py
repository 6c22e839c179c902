"""Docstrings say what and why in a few lines; measurement logs live in docs/ (issue #18).

Every module, class and function docstring in ``ppc_ros/`` and ``sim_node/`` has at most
15 lines, and no docstring or comment carries a measurement log: a timing or ratio next to a
word of its history (measured, before, was, p90, ...), an arrow between two such numbers, a
date or a commit hash. Measurements go to ``docs/benchmarks.md`` (generated from
``bench/results/``) and the reasoning to the topic doc.

Decision for classes with an ``Attributes:`` section (result dataclasses): the field list
does not count towards the 15 lines IF every entry is one line; a list with a multi-line
entry counts in full. Settings classes declare each field's one-line meaning with
``ppc_ros.settings.setting`` instead (test_settings_tables.py).

Run as a script to list the findings: ``./dev python test/unit/test_docstrings.py``.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ('ppc_ros', 'sim_node')
MAX_LINES = 15
# (path relative to the repository, qualified name) -> reason. Keep it empty if you can.
EXEMPT: dict[tuple[str, str], str] = {}

_NUM = r'\d+(?:[.,]\d+)?'
# A timing or a ratio: "0.9 ms", "12 µs", "3.5x", "0.04×" (not "900 × 600", a size).
_TIMING = re.compile(rf'{_NUM}\s*(?:ms|µs|us)\b|{_NUM}\s?[x×](?!\s*\d)(?!\w)')
# A timing of one machine on its own: "≈40 µs", "~4× cheaper", "10–30 ms".
_MEASURED = re.compile(rf'[≈~]\s*{_NUM}\s*(?:ms|µs|us|[x×])(?!\w)'
                       rf'|{_NUM}\s*[–-]\s*{_NUM}\s*(?:ms|µs)\b'
                       rf'|{_NUM}\s?[x×]\s+(?:faster|slower|cheaper|quicker|less|more)\b')
_HISTORY = re.compile(
    r'\b(?:measured|measurement|before|after|was|were|took|takes|costs?|p90|p95|p99|median|'
    r'faster|slower|cheaper|speed-?up|\w*bench\w*|rerun|previous(?:ly)?)\b', re.I)
_ARROW = re.compile(rf'{_NUM}\s*(?:ms|µs|us|s|%|x|×|k)?\s*(?:->|→)\s*{_NUM}')
_DATE = re.compile(r'\b20\d\d-[01]\d-[0-3]\d\b|\(\d\d:\d\d(?: run)?\)|\b\d\d:\d\d run\b')
_HASH = re.compile(r'\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b')


@dataclass(frozen=True)
class Finding:
    path: str
    line: int
    name: str
    problem: str

    def __str__(self) -> str:
        return f'{self.path}:{self.line}: {self.name}: {self.problem}'


def log_reason(text: str) -> str | None:
    """Why ``text`` reads as a measurement log, or None.

    A timing/ratio counts only together with a history word in the same sentence, so
    "control period 10 ms" or "a 2× margin" stay allowed.
    """
    flat = ' '.join(text.split())
    if m := _DATE.search(flat):
        return f'date {m.group(0)!r}'
    if m := _HASH.search(flat):
        return f'commit hash {m.group(0)!r}'
    if m := _MEASURED.search(flat):
        return f'measured timing {m.group(0)!r}'
    for sentence in re.split(r'(?<=[.;!?])\s+', flat):
        history = _HISTORY.search(sentence)
        if (m := _ARROW.search(sentence)) and (history or _TIMING.search(sentence)):
            return f'before -> after numbers {m.group(0)!r}: {sentence[:80]!r}'
        if (m := _TIMING.search(sentence)) and history:
            return f'measurement {m.group(0)!r} with {history.group(0)!r}: {sentence[:80]!r}'
    return None


def _attributes_split(doc: str) -> tuple[list[str], list[list[str]]]:
    """(prose lines, entries) of a docstring with an ``Attributes:`` section."""
    lines = doc.splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip() == 'Attributes:')
    prose = lines[: i + 1]
    entries: list[list[str]] = []
    indent = None
    k = i + 1
    while k < len(lines):
        line = lines[k]
        if line.strip():
            ind = len(line) - len(line.lstrip())
            indent = ind if indent is None else indent
            if ind < indent:
                break
            if ind == indent:
                entries.append([line])
            elif entries:
                entries[-1].append(line)
        k += 1
    return prose + lines[k:], entries


def docstring_findings(path: Path) -> list[Finding]:
    """Too-long and log-carrying docstrings of one file."""
    rel = path.relative_to(ROOT).as_posix()
    tree = ast.parse(path.read_text(), filename=rel)
    out = []
    nodes: list[tuple[ast.AST, str]] = [(tree, '<module>')]
    stack: list[tuple[ast.AST, str]] = [(tree, '')]
    while stack:
        parent, prefix = stack.pop()
        for child in ast.iter_child_nodes(parent):
            if isinstance(child, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                qual = f'{prefix}{child.name}'
                nodes.append((child, qual))
                stack.append((child, qual + '.'))
            else:
                stack.append((child, prefix))
    for node, name in nodes:
        doc = ast.get_docstring(node, clean=True)
        if doc is None or (rel, name) in EXEMPT:
            continue
        line = node.body[0].lineno if not isinstance(node, ast.Module) else 1
        if reason := log_reason(doc):
            out.append(Finding(rel, line, name, reason))
        counted = doc.splitlines()
        if isinstance(node, ast.ClassDef) and 'Attributes:' in [s.strip() for s in counted]:
            prose, entries = _attributes_split(doc)
            if all(len(entry) == 1 for entry in entries):
                counted = prose
        if len(counted) > MAX_LINES:
            out.append(Finding(rel, line, name, f'docstring of {len(counted)} lines '
                               f'(> {MAX_LINES})'))
    return out


def comment_findings(path: Path) -> list[Finding]:
    """Comment blocks (consecutive comment lines) that carry a measurement log."""
    rel = path.relative_to(ROOT).as_posix()
    blocks: list[tuple[int, list[str]]] = []
    last = -2
    for tok in tokenize.generate_tokens(io.StringIO(path.read_text()).readline):
        if tok.type != tokenize.COMMENT:
            continue
        row = tok.start[0]
        if row == last + 1 and blocks:
            blocks[-1][1].append(tok.string.lstrip('#'))
        else:
            blocks.append((row, [tok.string.lstrip('#')]))
        last = row
    out = []
    for row, texts in blocks:
        if reason := log_reason(' '.join(texts)):
            out.append(Finding(rel, row, 'comment', reason))
    return out


def source_files() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob('*.py'))


def all_findings() -> list[Finding]:
    out = []
    for path in source_files():
        out += docstring_findings(path) + comment_findings(path)
    return out


def test_log_patterns_are_caught():
    assert log_reason('paper_linear N = 150 p90 29 → 0.9 ms')
    assert log_reason('33 ms measured on this machine, 11.6 ms past the deadline')
    assert log_reason('the 22:07 run') and log_reason('since 2026-12-13')
    assert log_reason('rerun on a1b9f38 with fresh kernels')
    assert log_reason('the median was 3.2x slower')
    assert not log_reason('control period Ts (s, > 0), 10 ms by default')
    assert not log_reason('a 2× margin on the stopping distance')
    assert not log_reason('x_min, x_max (m); 0x10 is not a hash')


def test_docstrings_are_short_and_carry_no_logs():
    findings = all_findings()
    assert not findings, '\n' + '\n'.join(map(str, findings))


def test_every_exemption_is_still_needed():
    exempt = dict(EXEMPT)
    EXEMPT.clear()
    try:
        names = {(f.path, f.name) for f in all_findings()}
    finally:
        EXEMPT.update(exempt)
    for key, reason in exempt.items():
        assert reason and key in names, f'exemption {key} is not needed any more: remove it'


def _raw_long_count() -> int:
    """Docstrings longer than MAX_LINES counting every line (Attributes entries too)."""
    n = 0
    for path in source_files():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                doc = ast.get_docstring(node, clean=True)
                n += doc is not None and len(doc.splitlines()) > MAX_LINES
    return n


if __name__ == '__main__':
    found = all_findings()
    for f in found:
        print(f)
    long_ = sum('lines (>' in f.problem for f in found)
    logs = sum(f.problem.startswith(('measure', 'before', 'date', 'commit')) for f in found)
    print(f'{long_} docstrings > {MAX_LINES} lines ({_raw_long_count()} counting one-line '
          f'Attributes entries too), {logs} docstrings/comments with logs')
