"""
Give a pip-installed venv the ament layout that `ros2 run` and ament_index expect.

colcon does this on a real Jazzy install; pip puts console scripts in <prefix>/bin and (in
editable mode) skips data_files, so this links scripts between <prefix>/bin and
<prefix>/lib/bearing_health and builds <prefix>/share/... as colcon would.
"""

from pathlib import Path
import shutil
import sys

PACKAGE = 'bearing_health'
EXECUTABLES = ('vibration_source', 'defect_estimator', 'bearing-health')


def _link_missing(first, second):
    """Make whichever of two script paths is missing a symlink to the other one."""
    for path, other in ((first, second), (second, first)):
        if path.is_symlink() and not path.exists():
            path.unlink()
        if not path.exists() and other.exists() and not other.is_symlink():
            path.symlink_to(other)


def main(prefix, source):
    """Create the layout under ``prefix`` from the source tree ``source``."""
    prefix = Path(prefix).resolve()
    source = Path(source).resolve()
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    share = prefix / 'share' / PACKAGE
    lib = prefix / 'lib' / PACKAGE
    for folder in (index, share, lib):
        folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source / 'resource' / PACKAGE, index / PACKAGE)
    shutil.copyfile(source / 'package.xml', share / 'package.xml')
    for name in ('config', 'launch'):
        target = share / name
        if target.is_symlink() or target.is_file():
            target.unlink()
        elif target.is_dir():
            shutil.rmtree(target)
        target.symlink_to(source / name, target_is_directory=True)
    for name in EXECUTABLES:
        # setup.cfg's script_dir puts scripts in lib/<pkg> (as colcon does); a plain pip
        # install puts them in bin/. Link whichever is missing to the one that exists.
        _link_missing(prefix / 'bin' / name, lib / name)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1], sys.argv[2]))
