"""The documentation's links: every relative link in README.md and docs/ points at a file that
exists, every docs page is one click from the README, and the README stays a short front door
(at most 12 KB)."""

import re
from pathlib import Path
from urllib.parse import unquote

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
README_MAX_BYTES = 12 * 1024

# Fenced code blocks (``` or ~~~) and inline code spans are not Markdown; their brackets are code.
_FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,}).*?^ {0,3}\1[^\n]*$", re.S | re.M)
_CODE_SPAN = re.compile(r"(`+)(?!`).*?(?<!`)\1(?!`)", re.S)
# [text](target) and ![alt](target); the target may be <bracketed> and may carry a "title".
_INLINE = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*(<[^>\n]*>|[^\s()]+(?:\([^\s()]*\))?)"
                     r"(?:\s+(?:\"[^\"]*\"|'[^']*'|\([^)]*\)))?\s*\)")
# [label]: target (reference definitions)
_REFDEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*(<[^>\n]*>|\S+)", re.M)
# <img src=...>, <a href=...> (and any other tag's src/href)
_HTML = re.compile(r"<[a-zA-Z][^>]*?\s(?:src|href)\s*=\s*(\"[^\"]*\"|'[^']*'|[^\s>]+)", re.S)
_EXTERNAL = re.compile(r"^(?:[a-zA-Z][a-zA-Z0-9+.-]*:|//)")  # http:, https:, mailto:, //host


def doc_files() -> list[Path]:
    files = [README, *sorted((REPO / "docs").glob("*.md"))]
    files += [p for p in (REPO / "config" / "README.md", REPO / "paper_figures" / "README.md")
              if p.exists()]
    return files


def _strip_code(text: str) -> str:
    """Blank out fenced blocks and code spans, keeping line numbers."""
    def blank(m: re.Match) -> str:
        return re.sub(r"[^\n]", " ", m.group(0))
    return _CODE_SPAN.sub(blank, _FENCE.sub(blank, text))


def links(path: Path) -> list[tuple[int, str]]:
    """(line, target) of every link in a Markdown file, in order."""
    text = _strip_code(path.read_text(encoding="utf-8"))
    found = []
    for pattern in (_INLINE, _REFDEF, _HTML):
        for m in pattern.finditer(text):
            target = m.group(1).strip()
            if target[:1] in "<\"'" and target[-1:] in ">\"'":
                target = target[1:-1].strip()
            found.append((m.start(), text.count("\n", 0, m.start()) + 1, target))
    return [(line, target) for _, line, target in sorted(found)]


def local_target(source: Path, target: str) -> Path | None:
    """The file a relative link points at, or None for external links and pure anchors."""
    if not target or target.startswith("#") or _EXTERNAL.match(target):
        return None
    target = unquote(target.split("#", 1)[0].split("?", 1)[0])
    if not target:
        return None
    base = REPO if target.startswith("/") else source.parent
    return (base / target.lstrip("/")).resolve()


def test_link_parser_sees_markdown_and_html_links(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "See [a](a.md), ![b](img/b.png \"title\"), [c](<c d.md#part>), [web](https://x.org),\n"
        "[mail](mailto:x@y.z), [here](#here) and [e][ref].\n\n"
        "[ref]: ../e.md\n"
        '<a href="f.md"><img src=\'g.png\' width="40"></a>\n'
        "`[not](code.md)`\n\n```\n[nor](fenced.md)\n```\n",
        encoding="utf-8")
    targets = [t for _, t in links(page)]
    assert targets == ["a.md", "img/b.png", "c d.md#part", "https://x.org", "mailto:x@y.z",
                       "#here", "../e.md", "f.md", "g.png"]
    local = [local_target(page, t) for t in targets]
    assert local[0] == (tmp_path / "a.md").resolve()
    assert local[2] == (tmp_path / "c d.md").resolve()
    assert local[3:6] == [None, None, None]
    assert local[6] == (tmp_path.parent / "e.md").resolve()


def test_every_relative_link_points_at_a_file():
    files = doc_files()
    assert README in files and len(files) > 1, "README.md and docs/*.md should exist"
    broken = []
    for path in files:
        for line, target in links(path):
            dest = local_target(path, target)
            if dest is not None and not dest.exists():
                broken.append(f"{path.relative_to(REPO)}:{line}: {target}")
    assert not broken, f"{len(broken)} link(s) to missing files:\n" + "\n".join(broken)


def test_every_docs_page_is_linked_from_the_readme():
    linked = {local_target(README, t) for _, t in links(README)}
    missing = [str(p.relative_to(REPO)) for p in sorted((REPO / "docs").glob("*.md"))
               if p.resolve() not in linked]
    assert not missing, "docs pages the README does not link to: " + ", ".join(missing)


def test_readme_is_at_most_12_kb():
    size = README.stat().st_size
    assert size <= README_MAX_BYTES, (
        f"README.md is {size} bytes, over {README_MAX_BYTES}: move details into docs/")
