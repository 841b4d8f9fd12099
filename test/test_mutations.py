"""scripts/mutations.py stays runnable: each mutation's text is in its source once (a stale one would only be
found when someone runs it)."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'scripts'))
import mutations  # noqa: E402


def test_every_mutation_replaces_text_that_is_in_its_source_once():
    stale = [m.name for m in mutations.MUTATIONS if (ROOT / m.path).read_text().count(m.old) != 1]
    assert stale == []
    assert all((ROOT / test.split('::')[0]).exists() for m in mutations.MUTATIONS for test in m.tests)
