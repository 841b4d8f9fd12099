"""The files the README links or names exist: a moved test, module or document is found here, not by a reader."""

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
