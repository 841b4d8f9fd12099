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


def test_the_scripts_and_benchmarks_are_what_the_readme_says():
    script = {name: (ROOT / 'scripts' / name).read_text() for name in ('bench.sh', 'test.sh', 'setup.sh')}
    # bench.sh writes the study's table for the README's seed into docs/study
    assert 'python -m krpm_ros.tools.study -o docs/study' in script['bench.sh']
    # test.sh cleans the shared memory that killed processes left before the tests start
    assert script['test.sh'].index('fastdds shm clean') < script['test.sh'].index('python -m pytest')
    # setup.sh and a colcon build (setup.py) compile the core
    assert '-m krpm_ros.core.warm_up' in script['setup.sh']
    assert "'krpm_ros.core.warm_up'" in (ROOT / 'setup.py').read_text()
    # what the benchmarks compare against: pinocchio, in requirements/bench.txt only
    assert re.search(r'^pin==', (ROOT / 'requirements' / 'bench.txt').read_text(), re.M)
    # the sections the README points to in docs/performance.md, each written by its benchmark
    sections = set(re.findall(r'<!-- bench:(\w+) -->', (ROOT / 'docs' / 'performance.md').read_text()))
    assert {'core', 'message_cost', 'mock_floor', 'node_latency', 'node_latency_busy', 'node_latency_panda',
            'node_latency_udp', 'node_memory', 'service_round_trip', 'concurrent_start'} <= sections, sections
    # ...and the tables the README names in them: section core's collision table and its path table
    core = (ROOT / 'docs' / 'performance.md').read_text().split('<!-- bench:core -->')[1].split('<!-- /bench:core')[0]
    assert '| check every pair us |' in core and '| plan rows | configurations checked |' in core
