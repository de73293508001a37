"""Point the ROS wheels' exported CMake targets at this machine's Python and numpy headers.

The ros-jazzy-* wheels are built in a manylinux container, and their exported CMake targets keep that
container's include paths (/opt/python/cp311-cp311/...). CMake refuses an imported target whose
include directory does not exist, so before colcon can build an interface package these paths are
rewritten to the local Python include directory and numpy.get_include(). Idempotent: a second run
changes nothing and says so.
"""

import pathlib
import sys
import sysconfig

import numpy

BUILD_PYTHON_INCLUDE = '/opt/python/cp311-cp311/include/python3.11'
BUILD_NUMPY_INCLUDE = '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include'


def main() -> int:
    prefix = pathlib.Path(sys.prefix)
    replacements = {
        BUILD_NUMPY_INCLUDE: numpy.get_include(),
        BUILD_PYTHON_INCLUDE: sysconfig.get_paths()['include'],
    }
    for local in replacements.values():
        if not pathlib.Path(local).is_dir():
            print(f'repoint_cmake: local include directory {local} does not exist', file=sys.stderr)
            return 1
    changed = 0
    for path in sorted(prefix.glob('share/*/cmake/*.cmake')):
        text = path.read_text()
        new = text
        for old, local in replacements.items():
            new = new.replace(old, local)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f'repoint_cmake: {changed} CMake export file(s) repointed under {prefix}/share')
    return 0


if __name__ == '__main__':
    sys.exit(main())
