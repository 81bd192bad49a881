"""config/README.md documents every key of the workflow configuration, with the defaults the
workflow really uses; neither the table nor config/schema.yaml can gain a key the other lacks."""

import re
from pathlib import Path

import yaml

from raddqn.study.defaults import workflow_defaults

REPO = Path(__file__).resolve().parents[1]


def _table() -> dict[str, dict[str, str]]:
    text = (REPO / "config/README.md").read_text(encoding="utf-8")
    section = text.split("## The keys of `config.yaml`", 1)[1]
    rows = {}
    for line in section.splitlines():
        m = re.match(r"\| `(\w+)` \|(.*)\|\s*$", line)
        if m:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", m.group(2))]
            rows[m.group(1)] = dict(zip(("meaning", "type", "default", "allowed", "rules"),
                                        cells, strict=True))
    return rows


def _default(cell: str):
    """The YAML value in a default cell's first code span."""
    return yaml.safe_load(re.search(r"`([^`]*)`", cell).group(1))


def test_the_table_and_the_schema_name_the_same_keys():
    schema = yaml.safe_load((REPO / "config/schema.yaml").read_text())
    documented = set(_table())
    assert documented == set(schema["properties"]), (
        f"only in config/README.md: {sorted(documented - set(schema['properties']))}; "
        f"only in config/schema.yaml: {sorted(set(schema['properties']) - documented)}")


def test_every_key_of_config_yaml_is_documented_with_its_value():
    config = yaml.safe_load((REPO / "config/config.yaml").read_text())
    table = _table()
    for key, value in config.items():
        assert key in table, key
        assert _default(table[key]["default"]) == value, key


def test_package_defaults_are_documented_as_the_workflow_fills_them():
    table = _table()
    for key, value in workflow_defaults().items():
        assert _default(table[key]["default"]) == value, key


def test_every_documented_rule_exists():
    rules = set()
    for f in (REPO / "rules").glob("*.smk"):
        # a rule defined only under a condition (train_extra) is indented
        rules |= set(re.findall(r"^\s*rule (\w+):", f.read_text(), flags=re.M))
    rules |= set(re.findall(r"^rule (\w+):", (REPO / "Snakefile").read_text(), flags=re.M))
    for key, row in _table().items():
        if row["rules"] == "every rule":
            continue
        named = set(re.findall(r"`(\w+)`", row["rules"]))
        assert named, key
        assert named <= rules, (key, named - rules)
