"""Point the ROS wheels' build-time paths at this machine (run with the venv's python).

The ros-kilted-* wheels are built in a manylinux image whose interpreter lives in
/opt/python/cp3XX-cp3XX.  Their CMake exports (share/<pkg>/cmake/*.cmake) name
that image's Python and numpy include folders, so compiling an interface package
against them fails with "Python.h: No such file".  The ament index also records
that prefix as each package's parent prefix.  Rewrite both to this interpreter's
include folder, numpy.get_include() and the venv.  Idempotent: a second run finds
nothing to change.
"""
import glob
import os
import re
import sys
import sysconfig

import numpy

VENV = sys.prefix
ROOT = r'/opt/python/cp3\d+-cp3\d+t?'   # manylinux interpreter prefix ('t' = free-threaded)
SUBSTITUTIONS = [
    (re.compile(ROOT + r'/include/python3\.\d+t?'), sysconfig.get_paths()['include']),
    (re.compile(ROOT + r'/lib/python3\.\d+t?/site-packages/numpy/(?:_core|core)/include'),
     numpy.get_include()),
    (re.compile(ROOT + r'(?![\w./-])'), VENV),     # the bare prefix (parent_prefix_path)
]


def main():
    share = os.path.join(VENV, 'share')
    files = glob.glob(os.path.join(share, '**', '*.cmake'), recursive=True)
    files += glob.glob(os.path.join(share, 'ament_index', 'resource_index', 'parent_prefix_path', '*'))
    changed, left = 0, []
    for path in files:
        with open(path, encoding='utf-8') as f:
            text = f.read()
        new = text
        for pattern, replacement in SUBSTITUTIONS:
            new = pattern.sub(replacement.replace('\\', '\\\\'), new)
        if new != text:
            with open(path, 'w', encoding='utf-8') as f:
                f.write(new)
            changed += 1
        if '/opt/python/' in new:
            left.append(path)
    if left:
        sys.exit('fix_wheel_paths: unknown /opt/python paths remain in:\n  ' + '\n  '.join(left))
    print(f'[setup] rewrote build-image paths in {changed} of {len(files)} CMake/ament files')


if __name__ == '__main__':
    main()
