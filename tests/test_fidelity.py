"""The fidelity table is data (config/paper/fidelity.csv): docs/fidelity.md and the report's
table are rendered from it, the code's pointers name its rows, and a bad file is one line."""

import re
from pathlib import Path

import pytest

from raddqn.cli import main
from raddqn.study.fidelity import COLUMNS, load_fidelity, to_csv, to_markdown

REPO = Path(__file__).resolve().parents[1]


def test_docs_page_is_the_rendered_table():
    rows = load_fidelity(REPO / "config/paper/fidelity.csv")
    assert (REPO / "docs/fidelity.md").read_text(encoding="utf-8") == to_markdown(rows), (
        "docs/fidelity.md is stale: run `raddqn fidelity --format md --out docs/fidelity.md`")


def test_rendered_tables_hold_every_row_and_mark_empty_cells():
    rows = load_fidelity()
    md = to_markdown(rows).splitlines()
    table = [ln for ln in md if ln.startswith("| ") and not ln.startswith("| aspect")]
    assert len(table) == len(rows) >= 20
    assert any(r["option"] == "" for r in rows)
    assert all(" |  |" not in ln for ln in table)  # empty cells are drawn as "—"
    lines = to_csv(rows).splitlines()
    assert len(lines) == len(rows) + 1 and lines[0].startswith("aspect,paper,")


def test_every_fidelity_row_the_code_points_at_exists():
    aspects = {r["aspect"] for r in load_fidelity()}
    named = set()
    for p in (REPO / "src/raddqn").rglob("*.py"):
        text = re.sub(r"\s+", " ", p.read_text(encoding="utf-8"))
        for m in re.finditer(r"docs/fidelity\.md``?,? rows? ((?:\"[^\"]+\"(?:, )?)+)", text):
            named |= set(re.findall(r"\"([^\"]+)\"", m.group(1)))
    assert {"exploration peek", "S_f in Algorithm 2", "exit pull"} <= named  # the scan works
    assert named <= aspects, named - aspects


def test_algorithm_files_open_with_their_algorithm():
    for name, opening in (("exploration", "Paper Algorithm 1"), ("sync", "Paper Algorithm 2")):
        doc = (REPO / f"src/raddqn/agent/{name}.py").read_text(encoding="utf-8")
        assert doc.startswith(f'"""{opening}'), name
        assert "docs/fidelity.md" in doc.split('"""')[1], name


@pytest.mark.parametrize("text, reason", [
    ("topic,paper,release,ours,option\nframe,a,b,c,d\n", "the header must be"),
    (",".join(COLUMNS) + "\nframe,a,b,c\n", "line 2: expected 5 fields"),
    (",".join(COLUMNS) + "\nframe,a,b,c,d\nframe,e,f,g,h\n", "line 3: aspect 'frame' is listed twice"),
    (",".join(COLUMNS) + "\nframe,a,b,,d\n", "line 2: aspect and ours must not be empty"),
    (",".join(COLUMNS) + "\n", "has no rows"),
    ("", "the header must be"),
])
def test_a_bad_table_is_one_line_and_writes_nothing(tmp_path, capsys, text, reason):
    bad = tmp_path / "fidelity.csv"
    bad.write_text(text, encoding="utf-8")
    out = tmp_path / "out.md"
    assert main(["fidelity", "--table", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err and reason in err
    assert not out.exists()


def test_the_command_writes_the_report_table(tmp_path):
    out = tmp_path / "report" / "fidelity.csv"
    assert main(["fidelity", "--format", "csv", "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == to_csv(load_fidelity())
