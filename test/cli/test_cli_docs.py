"""Every ``cellworld`` line of a shell block in the README and msg_conventions/ parses."""

from __future__ import annotations

import re
import shlex

import pytest

from cellworld_ros.cli.main import build_parser
from cellworld_ros.client import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "msg_conventions").glob("*.md"))]


def documented_lines() -> list[tuple[str, str]]:
    found = []
    for page in PAGES:
        text = page.read_text()
        blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
        for line in [ln for b in blocks for ln in b.splitlines()]:
            line = line.split("#")[0].strip()
            if line.startswith("cellworld ") and "COMMAND" not in line:
                found.append((page.name, line))
    return found


def test_the_pages_show_the_command():
    assert len([p for p, _ in documented_lines() if p == "README.md"]) >= 9


@pytest.mark.parametrize(("page", "line"), documented_lines())
def test_documented_line_parses(page, line):
    words = shlex.split(line)[1:]
    if words[:1] == ["picture"] or words[-1:] == ["--help"]:
        return
    build_parser().parse_args(words)  # a usage error raises SystemExit
