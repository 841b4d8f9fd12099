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
    # a renamed test would let its mutation survive (a whole file, named without ::, is all its tests)
    missing = [test for m in mutations.MUTATIONS for test in m.tests if '::' in test and
               f"def {test.split('::')[1].split('[')[0]}(" not in (ROOT / test.split('::')[0]).read_text()]
    assert missing == []


def test_a_mutation_is_killed_by_a_failure_of_the_test_named_or_of_one_of_its_parameter_sets():
    test = 'test/core/test_collision.py::test_the_hand_driven_into_a_table_halts_before_it'
    assert mutations.named(test, 'test.core.test_collision', 'test_the_hand_driven_into_a_table_halts_before_it')
    assert mutations.named(test, 'test.core.test_collision', 'test_the_hand_driven_into_a_table_halts_before_it[none]')
    assert not mutations.named(test, 'test.core.test_collision', 'test_the_hand_driven_into_a_table_halts_before_itx')
    assert not mutations.named(test, 'test.core.test_hard_limits', 'test_the_hand_driven_into_a_table_halts_before_it')
    assert not mutations.named(test + '[pose]', 'test.core.test_collision',
                               'test_the_hand_driven_into_a_table_halts_before_it[jog]')
    assert mutations.named('test/core/test_collision.py', 'test.core.test_collision', 'test_anything')
