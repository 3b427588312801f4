"""The documentation renders and stays inside the repository.

README.md and docs/**/*.md are parsed with markdown-it-py (CommonMark with GitHub's
tables). A table whose rows do not all have the header's cell count, or lines written
as a table that do not render as one, fail; so does a link or image that does not
resolve to a file inside the repository, or that points outside it (../ out of the
tree, file://, http(s)://: the paper is cited in plain text and in CITATION.cff).
Every tracked text file is searched for words about how the project was made.
"""
from __future__ import annotations

import io
import re
import subprocess
import tokenize
from pathlib import Path
from urllib.parse import unquote

import pytest
from markdown_it import MarkdownIt

ROOT = Path(__file__).resolve().parents[1]
PARSER = MarkdownIt('commonmark').enable('table')
# Pages a link may name before they exist in the tree (a generated page not yet written);
# the rest of the link check still applies to them. Empty while every page is committed.
PLANNED_PAGES: frozenset[str] = frozenset()
DEVELOPMENT_WORDS = re.compile(
    r'\bsessions?\b|closing note|\bthis run\b|previous suite|\.\./shared|shared/design'
    r'|issue #', re.IGNORECASE)
# notes that a clone does not have (upper case: docs/control.md is the page that has it)
ABSENT_NOTES = re.compile(r'\b(?:CONTROL|ROSBAG2-MCAP|RCLPY-PERFORMANCE|HOUSE-STYLE'
                          r'|VEHICLE-INTERFACES)\.md\b|tune notes')
# the changelog may speak of history; this file has to name the words it looks for
DEVELOPMENT_WORDS_EXEMPT = frozenset({'CHANGELOG.md', 'test/test_docs.py'})
TEXT_SUFFIXES = frozenset({'.md', '.py', '.txt', '.yaml', '.yml', '.cfg', '.toml', '.ini',
                           '.xml', '.cff', ''})


def markdown_files() -> list[Path]:
    return [ROOT / 'README.md', *sorted((ROOT / 'docs').rglob('*.md'))]


def split_cells(line: str) -> list[str]:
    """Cells of a GitHub table row: split at pipes not escaped with a backslash, the
    leading and trailing pipe dropped (pipes inside code spans split too, as on GitHub)."""
    text = line.strip()
    if text.startswith('|'):
        text = text[1:]
    if text.endswith('|') and not text.endswith('\\|'):
        text = text[:-1]
    return re.split(r'(?<!\\)\|', text)


def table_problems(text: str) -> list[str]:
    """Tables whose rows differ from the header in cell count, and lines that look like
    a table row (start with a pipe) but are not part of any rendered table or code."""
    lines = text.splitlines()
    in_table: set[int] = set()
    in_code: set[int] = set()
    problems = []
    for tok in PARSER.parse(text):
        if tok.map is None:
            continue
        start, end = tok.map
        if tok.type == 'table_open':
            in_table.update(range(start, end))
            head = len(split_cells(lines[start]))
            for n in range(start + 1, end):
                cells = len(split_cells(lines[n]))
                if cells != head:
                    problems.append(f'line {n + 1}: {cells} cells, the header has {head}')
        elif tok.type in ('fence', 'code_block', 'html_block'):
            in_code.update(range(start, end))
    for n, line in enumerate(lines):
        if line.lstrip().startswith('|') and n not in in_table and n not in in_code:
            problems.append(f'line {n + 1}: written as a table row but renders as text')
    return problems


def link_targets(text: str) -> list[str]:
    """Every link and image target of a Markdown text, autolinks included."""
    found = []

    def walk(tokens) -> None:
        for tok in tokens:
            if tok.type == 'link_open':
                found.append(str(tok.attrs.get('href', '')))
            elif tok.type == 'image':
                found.append(str(tok.attrs.get('src', '')))
            if tok.children:
                walk(tok.children)
    walk(PARSER.parse(text))
    return found


def link_problem(page: Path, target: str) -> str | None:
    """Why ``target``, linked from ``page``, is not a file inside the repository."""
    if re.match(r'^[a-zA-Z][a-zA-Z0-9+.-]*:', target) or target.startswith('//'):
        return f'{target}: points outside the repository (cite in plain text instead)'
    path = unquote(target.split('#', 1)[0])
    if not path:
        return anchor_problem(page, target)           # an anchor on the same page
    resolved = (ROOT / path.lstrip('/') if path.startswith('/')
                else page.parent / path).resolve()
    if not resolved.is_relative_to(ROOT):
        return f'{target}: leaves the repository'
    relative = resolved.relative_to(ROOT).as_posix()
    if not resolved.exists() and relative not in PLANNED_PAGES:
        return f'{target}: no such file ({relative})'
    return anchor_problem(resolved, target)


def heading_anchors(text: str) -> set[str]:
    """The anchors GitHub gives a page's headings: the text lower-cased, punctuation but
    hyphens and underscores dropped, spaces made hyphens; a repeat gets -1, -2, ..."""
    tokens = PARSER.parse(text)
    anchors: set[str] = set()
    for opening, inline in zip(tokens, tokens[1:]):
        if opening.type != 'heading_open':
            continue
        words = ''.join(c.content for c in inline.children or [] if c.type in ('text',
                                                                              'code_inline'))
        slug = re.sub(r'[^\w\- ]', '', words.strip().lower()).replace(' ', '-')
        name, n = slug, 0
        while name in anchors:
            n += 1
            name = f'{slug}-{n}'
        anchors.add(name)
    return anchors


def anchor_problem(page: Path, target: str) -> str | None:
    """Why the ``#anchor`` of ``target`` names no heading of the Markdown ``page``."""
    _, hashed, anchor = target.partition('#')
    if not hashed or not anchor or page.suffix != '.md' or not page.exists():
        return None
    if unquote(anchor) not in heading_anchors(page.read_text(encoding='utf-8')):
        return f'{target}: no heading #{anchor} in {page.relative_to(ROOT).as_posix()}'
    return None


def tracked_text_files() -> list[Path]:
    out = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.split()
    return [ROOT / name for name in out
            if name not in DEVELOPMENT_WORDS_EXEMPT and Path(name).suffix in TEXT_SUFFIXES
            and (ROOT / name).is_file()]


def prose(path: Path) -> str:
    """The text a reader reads: of Python, the comments and strings (an identifier such
    as a recording session's fixture is no prose); of anything else, all of it."""
    text = path.read_text(encoding='utf-8', errors='replace')
    if path.suffix != '.py':
        return text
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(text).readline))
    except (tokenize.TokenError, SyntaxError):
        return text
    return '\n'.join(t.string for t in tokens if t.type in (tokenize.COMMENT, tokenize.STRING))


@pytest.mark.parametrize('page', markdown_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_table_renders_with_the_header_cell_count(page: Path) -> None:
    assert table_problems(page.read_text(encoding='utf-8')) == []


@pytest.mark.parametrize('page', markdown_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_links_and_images_resolve_inside_the_repository(page: Path) -> None:
    problems = [p for t in link_targets(page.read_text(encoding='utf-8'))
                if (p := link_problem(page, t))]
    assert problems == []


def test_no_tracked_text_speaks_of_how_the_project_was_made() -> None:
    hits = []
    for path in tracked_text_files():
        for n, line in enumerate(prose(path).splitlines(), 1):
            if DEVELOPMENT_WORDS.search(line) or ABSENT_NOTES.search(line):
                hits.append(f'{path.relative_to(ROOT)}: {line.strip()[:100]}')
    assert hits == []


def test_readme_is_a_page_read_in_minutes() -> None:
    lines = (ROOT / 'README.md').read_text(encoding='utf-8').splitlines()
    assert len(lines) <= 260, f'README.md has {len(lines)} lines; reference goes in docs/'


def test_every_test_the_readme_names_exists() -> None:
    """The safety table names the test behind each line: a renamed test breaks it."""
    text = (ROOT / 'README.md').read_text(encoding='utf-8')
    named = re.findall(r'`(test_\w+\.py)(?:::(test_\w+))?`', text)
    assert len(named) >= 5
    tests = {p.name: p for p in ROOT.glob('*/test/test_*.py')} | {
        p.name: p for p in (ROOT / 'test').glob('test_*.py')}
    missing = [f'{f}::{t}' if t else f for f, t in named
               if f not in tests or (t and f'def {t}(' not in tests[f].read_text())]
    assert missing == []


def test_docs_index_lists_every_page() -> None:
    index = (ROOT / 'docs' / 'index.md').read_text(encoding='utf-8')
    listed = {Path(t).name for t in link_targets(index)}
    pages = ({p.name for p in (ROOT / 'docs').glob('*.md')}
             | {Path(p).name for p in PLANNED_PAGES}) - {'index.md'}
    assert pages - listed == set()


# --- the checks themselves fail on what they are meant to catch -------------------------
def test_a_table_with_a_wrong_delimiter_row_is_caught() -> None:
    broken = '| a | b |\n|---|---|---|\n| 1 | 2 |\n'
    assert table_problems(broken)
    short_row = '| a | b |\n|---|---|\n| 1 |\n'
    assert table_problems(short_row) == ['line 3: 1 cells, the header has 2']
    fine = 'text\n\n| a | b |\n|---|---|\n| 1 | `x \\| y` |\n\n```\n| not | a table\n```\n'
    assert table_problems(fine) == []


def test_links_outside_the_repository_are_caught() -> None:
    page = ROOT / 'README.md'
    for target in ('https://example.org/x', 'http://a', 'file:///etc/passwd',
                   '../shared/design/CONTROL.md', 'docs/no-such-page.md', '//host/x',
                   '#no-such-heading', 'docs/architecture.md#no-such-heading'):
        assert link_problem(page, target), target
    for target in ('docs/index.md', 'LICENSE', '#two-commands', 'docs/safety.md',
                   '#use-with-ros-2', 'docs/architecture.md#dds-discovery',
                   '#on-a-vehicle'):
        assert link_problem(page, target) is None, target
    assert heading_anchors('# A b\n## `auv-sim` flags, and more\n# A b\n') == {
        'a-b', 'auv-sim-flags-and-more', 'a-b-1'}
    text = '[a](https://x.org) ![f](docs/figures/none.png) <https://y.org>'
    assert link_targets(text) == ['https://x.org', 'docs/figures/none.png', 'https://y.org']


def test_development_words_are_caught() -> None:
    for line in ('as the previous suite showed', 'see ../shared/design/X.md',
                 'fixed in issue #12', 'in this session', 'This run measured'):
        assert DEVELOPMENT_WORDS.search(line), line
    for line in ('a recording fixture', 'the run measured', 'issue 12 of the vehicle'):
        assert not DEVELOPMENT_WORDS.search(line), line
    assert ABSENT_NOTES.search('see CONTROL.md 2.4')
    assert not ABSENT_NOTES.search('see docs/control.md 2.4')
