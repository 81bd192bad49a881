"""The scenario catalogue: contents of config/cases.yaml, defaults, and validation errors."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from raddqn.world.cases import Case, CaseError, Source, case_from_dict, get_case, load_catalogue

REPO = Path(__file__).resolve().parents[1]
CATALOGUE = REPO / "config" / "cases.yaml"


@pytest.fixture(scope="module")
def cat() -> dict[str, Case]:
    return load_catalogue(CATALOGUE)


def _sources(case: Case) -> list[tuple[tuple[int, int], float]]:
    return [(s.pos, s.strength) for s in case.sources]


# -- the shipped catalogue -------------------------------------------------------------------
def test_catalogue_ids_in_file_order(cat):
    assert list(cat) == ["case1", "case2", "case3", "case4", "case5", "v1", "v2", "v3", "release"]
    for cid, case in cat.items():
        assert case.id == cid


def test_default_path_is_the_repository_catalogue(monkeypatch):
    monkeypatch.delenv("RADDQN_CASES", raising=False)
    assert list(load_catalogue()) == list(load_catalogue(CATALOGUE))


def test_case1_and_case2_sources(cat):
    assert _sources(cat["case1"]) == [((2, 2), 5.0), ((7, 7), 5.0)]
    assert _sources(cat["case2"]) == [((2, 2), 5.0), ((4, 4), 5.0)]
    assert cat["case1"].n_sources == 2


@pytest.mark.parametrize(
    "cid, strengths",
    [("v1", (5, 5, 5)), ("v2", (100, 5, 5)), ("v3", (100, 100, 5)), ("release", (25, 25, 5))],
)
def test_three_source_layouts(cat, cid, strengths):
    case = cat[cid]
    assert [s.pos for s in case.sources] == [(0, 6), (9, 6), (6, 0)]
    assert tuple(s.strength for s in case.sources) == tuple(float(v) for v in strengths)
    assert [s.name for s in case.sources] == ["S1", "S2", "S3"]
    assert case.n_sources == 3


def test_every_case_has_provenance_title_and_defaults(cat):
    for case in cat.values():
        assert case.provenance.strip(), case.id
        assert case.title.strip(), case.id
        assert "\n" not in case.provenance  # folded YAML scalar, stripped
        assert case.grid_size == 10
        assert case.start == (0, 9)
        assert case.exit == (9, 0)


def test_cell_index_is_row_major_y_times_n_plus_x(cat):
    c = cat["case1"]
    assert c.cell((0, 0)) == 0
    assert c.cell((3, 0)) == 3
    assert c.cell((0, 9)) == 90
    assert c.cell((7, 2)) == 27


def test_get_case_by_id_by_mapping_and_as_given(cat):
    assert get_case("case2", CATALOGUE) == cat["case2"]
    assert get_case(cat["v1"]) is cat["v1"]
    # Round trip through to_dict (which carries the id).
    assert get_case(cat["v3"].to_dict()) == cat["v3"]
    assert case_from_dict(cat["v3"].to_dict(), "v3") == cat["v3"]


def test_case_from_dict_builtin_defaults_and_overrides():
    d = {"title": "t", "provenance": " p ", "sources": [{"name": "a", "pos": [3, 4], "strength": 2}]}
    c = case_from_dict(d, "mine")
    assert (c.id, c.grid_size, c.start, c.exit) == ("mine", 10, (0, 9), (9, 0))
    assert c.sources == (Source("a", (3, 4), 2.0),)
    assert c.provenance == "p"
    c = case_from_dict({**d, "grid_size": 12, "start": [11, 11], "exit": [0, 0]}, "big")
    assert (c.grid_size, c.start, c.exit) == (12, (11, 11), (0, 0))
    c = case_from_dict({**d, "sources": []})
    assert c.sources == () and c.n_sources == 0


def _write(tmp_path: Path, text: str, name: str = "cases.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def test_file_defaults_and_per_case_overrides(tmp_path):
    p = _write(tmp_path, """\
        defaults:
          grid_size: 6
          start: [0, 0]
          exit: [5, 5]
        cases:
          a:
            title: A
            provenance: made up
            sources:
              - {name: S1, pos: [2, 3], strength: 1.5}
          b:
            title: B
            provenance: made up
            grid_size: 12
            start: [11, 0]
            exit: [0, 11]
            sources: []
        """)
    cat = load_catalogue(p)
    a, b = cat["a"], cat["b"]
    assert (a.grid_size, a.start, a.exit) == (6, (0, 0), (5, 5))
    assert a.sources == (Source("S1", (2, 3), 1.5),)
    assert (b.grid_size, b.start, b.exit) == (12, (11, 0), (0, 11))
    assert get_case("b", p) == b


def test_partial_defaults_fall_back_to_builtin(tmp_path):
    p = _write(tmp_path, """\
        defaults:
          grid_size: 12
        cases:
          a: {title: A, provenance: x, sources: []}
        """)
    a = load_catalogue(p)["a"]
    assert (a.grid_size, a.start, a.exit) == (12, (0, 9), (9, 0))


def test_env_variable_selects_catalogue(tmp_path, monkeypatch):
    p = _write(tmp_path, """\
        cases:
          only: {title: A, provenance: x, sources: []}
        """)
    monkeypatch.setenv("RADDQN_CASES", str(p))
    assert list(load_catalogue()) == ["only"]


# -- bad catalogues ---------------------------------------------------------------------------
GOOD_SOURCES = """\
      - {name: S1, pos: [2, 2], strength: 5}
      - {name: S2, pos: [7, 7], strength: 5}
"""


def _one_case(tmp_path: Path, body: str, cid: str = "bad") -> Path:
    """A catalogue with a good case first and the case ``cid`` with ``body`` (YAML lines)."""
    text = (
        "cases:\n"
        "  good:\n"
        "    title: fine\n"
        "    provenance: fine\n"
        "    sources:\n" + textwrap.indent(GOOD_SOURCES, "  ")
        + f"  {cid}:\n" + textwrap.indent(textwrap.dedent(body), "    ")
    )
    return _write(tmp_path, text)


def _assert_one_line(err: CaseError, *parts: str) -> str:
    msg = str(err)
    assert "\n" not in msg and "\r" not in msg, msg
    for part in parts:
        assert part in msg, (part, msg)
    return msg


BASE = """\
title: t
provenance: p
"""

BAD_CASES = {
    # id: (case body, field expected in the message, words of the reason)
    "source_outside": (BASE + "sources:\n  - {name: S1, pos: [10, 3], strength: 5}\n",
                       "sources[0].pos", "outside"),
    "source_negative_coord": (BASE + "sources:\n  - {name: S1, pos: [-1, 3], strength: 5}\n",
                              "sources[0].pos", "outside"),
    "source_on_start": (BASE + "sources:\n  - {name: S1, pos: [0, 9], strength: 5}\n",
                        "sources[0].pos", "start"),
    "source_on_exit": (BASE + "sources:\n  - {name: S1, pos: [1, 1], strength: 5}\n"
                       "  - {name: S2, pos: [9, 0], strength: 5}\n",
                       "sources[1].pos", "exit"),
    "two_on_one_cell": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: 5}\n"
                        "  - {name: S2, pos: [4, 4], strength: 1}\n",
                        "sources[1].pos", "S1"),
    "zero_strength": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: 0}\n",
                      "sources[0].strength", "positive"),
    "negative_strength": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: -2.5}\n",
                          "sources[0].strength", "positive"),
    "inf_strength": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: .inf}\n",
                     "sources[0].strength", "finite"),
    "nan_strength": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: .nan}\n",
                     "sources[0].strength", "positive"),
    "start_is_exit": (BASE + "start: [3, 3]\nexit: [3, 3]\nsources: []\n", "exit", "same cell"),
    "grid_one": (BASE + "grid_size: 1\nstart: [0, 0]\nexit: [0, 0]\nsources: []\n",
                 "grid_size", "at least 2"),
    "grid_zero": (BASE + "grid_size: 0\nsources: []\n", "grid_size", "at least 2"),
    "start_outside_override_grid": (BASE + "grid_size: 5\nsources: []\n", "start", "outside"),
    "missing_title": ("provenance: p\nsources: []\n", "title", "missing"),
    "missing_sources": (BASE, "sources", "missing"),
    "missing_provenance": ("title: t\nsources: []\n", "provenance", "missing"),
    "missing_source_strength": (BASE + "sources:\n  - {name: S1, pos: [4, 4]}\n",
                                "sources[0].strength", "missing"),
    "unknown_key": (BASE + "colour: red\nsources: []\n", "colour", "unknown"),
    "unknown_source_key": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: 1, z: 0}\n",
                           "sources[0].z", "unknown"),
    "strength_string": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: five}\n",
                        "sources[0].strength", "number"),
    "strength_bool": (BASE + "sources:\n  - {name: S1, pos: [4, 4], strength: true}\n",
                      "sources[0].strength", "number"),
    "pos_short": (BASE + "sources:\n  - {name: S1, pos: [1], strength: 1}\n",
                  "sources[0].pos", "pair"),
    "pos_float": (BASE + "sources:\n  - {name: S1, pos: [1.0, 2], strength: 1}\n",
                  "sources[0].pos", "pair"),
    "pos_string": (BASE + "sources:\n  - {name: S1, pos: '1,2', strength: 1}\n",
                   "sources[0].pos", "pair"),
    "grid_float": (BASE + "grid_size: 2.5\nsources: []\n", "grid_size", "integer"),
    "grid_bool": (BASE + "grid_size: true\nsources: []\n", "grid_size", "integer"),
    "title_int": ("title: 3\nprovenance: p\nsources: []\n", "title", "string"),
    "provenance_list": ("title: t\nprovenance: [a]\nsources: []\n", "provenance", "string"),
    "sources_mapping": (BASE + "sources: {name: S1}\n", "sources", "list"),
    "source_not_mapping": (BASE + "sources:\n  - 7\n", "sources[0]", "mapping"),
    "source_name_empty": (BASE + "sources:\n  - {name: '', pos: [4, 4], strength: 1}\n",
                          "sources[0].name", "non-empty"),
    "start_triple": (BASE + "start: [0, 9, 1]\nsources: []\n", "start", "pair"),
}


@pytest.mark.parametrize("cid", sorted(BAD_CASES))
def test_bad_case_is_one_line_with_file_case_and_field(tmp_path, cid):
    body, field, reason = BAD_CASES[cid]
    p = _one_case(tmp_path, body, cid)
    with pytest.raises(CaseError) as ei:
        load_catalogue(p)
    msg = _assert_one_line(ei.value, str(p), f"case '{cid}'", reason)
    # The field is named right after the case: "file: case 'id': field: reason".
    assert msg.startswith(f"{p}: case '{cid}': {field}: "), msg


def test_case_error_is_a_value_error():
    assert issubclass(CaseError, ValueError)


def test_bad_mapping_through_case_from_dict_names_field():
    d = {"title": "t", "provenance": "p", "sources": [{"name": "a", "pos": [0, 9], "strength": 1}]}
    with pytest.raises(CaseError) as ei:
        case_from_dict(d, "mine", "somewhere.yaml")
    _assert_one_line(ei.value, "somewhere.yaml", "case 'mine'", "sources[0].pos", "start")
    with pytest.raises(CaseError) as ei:
        get_case({**d, "sources": [], "grid_size": 2.5})
    _assert_one_line(ei.value, "<dict>", "case 'custom'", "grid_size")


def test_unknown_case_id(tmp_path):
    with pytest.raises(CaseError) as ei:
        get_case("nope", CATALOGUE)
    msg = _assert_one_line(ei.value, str(CATALOGUE), "case 'nope'", "id", "unknown")
    assert "case1" in msg and "release" in msg  # lists the known ids
    p = _write(tmp_path, "cases:\n  a: {title: A, provenance: x, sources: []}\n")
    with pytest.raises(CaseError) as ei:
        get_case("case1", p)
    _assert_one_line(ei.value, str(p), "case 'case1'", "id", "known: a")


@pytest.mark.parametrize(
    "text, field, reason",
    [
        ("", "file", "empty"),
        ("# only a comment\n", "file", "empty"),
        ("cases: [unclosed\n", "file", "YAML"),
        ("cases:\n  a: {title: A\n", "file", "YAML"),
        ("cases:\n\tbad: tab\n", "file", "YAML"),
        ("- a\n- b\n", "file", "mapping"),
        ("defaults: {grid_size: 10}\n", "cases", "missing"),
        ("cases: {}\n", "cases", "non-empty"),
        ("cases: [a, b]\n", "cases", "non-empty"),
        ("extra: 1\ncases:\n  a: {title: A, provenance: x, sources: []}\n", "extra", "unknown"),
        ("defaults: {grid_size: 1}\ncases:\n  a: {title: A, provenance: x, sources: []}\n",
         "defaults.grid_size", "at least 2"),
        ("defaults: {start: [0]}\ncases:\n  a: {title: A, provenance: x, sources: []}\n",
         "defaults.start", "pair"),
        ("defaults: {colour: 1}\ncases:\n  a: {title: A, provenance: x, sources: []}\n",
         "defaults.colour", "unknown"),
    ],
)
def test_bad_file_level_is_one_line_with_file_and_field(tmp_path, text, field, reason):
    p = _write(tmp_path, text)
    with pytest.raises(CaseError) as ei:
        load_catalogue(p)
    msg = _assert_one_line(ei.value, str(p), reason)
    assert msg.startswith(f"{p}: {field}: "), msg


def test_invalid_yaml_names_line(tmp_path):
    p = _write(tmp_path, "cases:\n  a: {title: A, provenance: x, sources: []}\n  b: [\n")
    with pytest.raises(CaseError) as ei:
        load_catalogue(p)
    _assert_one_line(ei.value, str(p), "file", "not valid YAML at line")


def test_missing_file(tmp_path):
    p = tmp_path / "does-not-exist.yaml"
    with pytest.raises(CaseError) as ei:
        load_catalogue(p)
    _assert_one_line(ei.value, str(p), "file", "cannot read")
    with pytest.raises(CaseError) as ei:
        get_case("case1", p)
    _assert_one_line(ei.value, str(p), "file", "cannot read")


def test_unreadable_file_a_directory(tmp_path):
    with pytest.raises(CaseError) as ei:
        load_catalogue(tmp_path)
    _assert_one_line(ei.value, str(tmp_path), "file", "cannot read")


def test_file_not_utf8_is_a_case_error(tmp_path):
    # A catalogue saved as Latin-1: reading it as UTF-8 fails. This is an unreadable file and
    # must be reported like one, not escape as a bare UnicodeDecodeError.
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"cases:\n  a: {title: \xe9t\xe9, provenance: x, sources: []}\n")
    with pytest.raises(CaseError) as ei:
        load_catalogue(p)
    msg = _assert_one_line(ei.value, str(p), "file")
    assert msg.startswith(f"{p}: file: "), msg


@pytest.mark.parametrize(
    "text",
    [
        'cases:\n  a: {title: A, provenance: x, sources: [], "co\\nlour": 1}\n',
        'cases:\n  "a\\nb": {title: 3, provenance: x, sources: []}\n',
    ],
    ids=["key-with-newline", "case-id-with-newline"],
)
def test_message_stays_one_line_with_newline_in_names(tmp_path, text):
    # YAML allows quoted keys with escaped newlines; the message must still be one line.
    p = _write(tmp_path, text)
    with pytest.raises(CaseError) as ei:
        load_catalogue(p)
    _assert_one_line(ei.value, str(p))
