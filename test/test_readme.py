"""The files the README links or names exist: a moved test, module or document is found here, not by a reader."""

import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / 'README.md').read_text()


def test_every_file_the_readme_links_or_names_exists():
    links = re.findall(r'\]\(([^)#\s]+)\)', README)
    named = re.findall(r'`([\w./-]+/[\w.-]+\.(?:py|md|yaml|urdf|sh|txt|png|xml|c))`', README)
    assert len(links) >= 3 and len(named) >= 50
    # a module path may be given inside the package (core/rrl.py)
    missing = sorted({p for p in links + named if not (ROOT / p).exists() and not (ROOT / 'krpm_ros' / p).exists()})
    assert missing == []


def test_every_function_the_code_map_names_is_in_its_module():
    # "Where the paper is in the code": in each row, `krpm_ros/module.py`: `name`, `name(...)` up to a `;`
    table = README[README.index('## Where the paper is in the code'):]
    table = table[:table.index('\n\n', table.index('| paper | code |'))]
    named = []
    for row in table.splitlines()[2:]:
        for module, names in re.findall(r'`krpm_ros/([\w/]+)\.py`:?([^;`]*(?:`[^`/]*`[^;`]*)*)', row.split('|')[2]):
            named += [(module.replace('/', '.'), name) for name in re.findall(r'`(\w+)', names)]
    assert len(named) >= 15
    missing = [(m, n) for m, n in named if not hasattr(importlib.import_module(f'krpm_ros.{m}'), n)]
    assert missing == []
