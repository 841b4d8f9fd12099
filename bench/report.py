"""What the benchmark scripts share: summary statistics, a printed table, the JSON file, progress lines."""

import json
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / 'out' / 'bench'


def summary(values, scale=1.0):
    """n, median, min, max, p99 of `values` (times `scale`, e.g. 1e3 for s -> ms); NaNs when empty."""
    v = np.asarray(values, dtype=float) * scale
    if v.size == 0:
        return {'n': 0, 'median': float('nan'), 'min': float('nan'), 'max': float('nan'), 'p99': float('nan')}
    return {'n': int(v.size), 'median': float(np.median(v)), 'min': float(v.min()), 'max': float(v.max()),
            'p99': float(np.percentile(v, 99))}


def over_runs(runs, key):
    """median, min, max over repeated runs of the number runs[i][key]."""
    values = [run[key] for run in runs]
    return {'median': float(np.median(values)), 'min': float(np.min(values)), 'max': float(np.max(values))}


def spread(stats, digits=3):
    """'median [min, max]' of a dict from summary() or over_runs()."""
    return f"{stats['median']:.{digits}g} [{stats['min']:.{digits}g}, {stats['max']:.{digits}g}]"


def print_table(headers, rows):
    """A plain aligned text table."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    for k, row in enumerate(cells):
        print('  '.join(c.rjust(w) for c, w in zip(row, widths)))
        if k == 0:
            print('  '.join('-' * w for w in widths))


def progress(text):
    """A progress line on stderr (the table goes to stdout)."""
    print(f'[{time.strftime("%H:%M:%S")}] {text}', file=sys.stderr, flush=True)


def add_json_option(parser, name):
    """--json PATH, default out/bench/NAME.json."""
    parser.add_argument('--json', type=Path, default=OUT / f'{name}.json',
                        help='write the figures here (default: out/bench/%(prog)s.json)'.replace(
                            '%(prog)s.json', f'{name}.json'))


def machine():
    """What the figures were measured on, and what else was running (the busiest other processes)."""
    try:
        top = subprocess.run(['ps', '-eo', 'pcpu,comm', '--sort=-pcpu', '--no-headers'], capture_output=True,
                             text=True, timeout=5).stdout.splitlines()[:5]
    except (OSError, subprocess.SubprocessError):
        top = []
    return {'python': platform.python_version(), 'cpus': len(_allowed_cpus()), 'load_average': _load(),
            'busiest_processes_at_end': [line.strip() for line in top],
            'date': time.strftime('%Y-%m-%dT%H:%M:%S%z')}


def stolen_seconds():
    """CPU time the hypervisor gave to other guests while this machine wanted it (steal, /proc/stat), s, all
    CPUs together: a virtual machine whose host is busy loses it, and every figure of the nodes grows with it."""
    import os
    try:
        return int(Path('/proc/stat').read_text().split(maxsplit=9)[8]) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return float('nan')


def _allowed_cpus():
    import os
    return os.sched_getaffinity(0)


def _load():
    try:
        return [float(x) for x in Path('/proc/loadavg').read_text().split()[:3]]
    except OSError:
        return []


def write_json(path, data):
    """Write the figures (with the machine facts) and say where."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = dict(data, machine=machine())
    path.write_text(json.dumps(data, indent=2, default=float) + '\n')
    print(f'figures written to {path}')
