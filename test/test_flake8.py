"""ament_flake8 over the package, its tests and tools (ROS 2 style: 99 columns, google order)."""

import pytest

LINTED = ['bearing_health', 'test', 'tools', 'setup.py']


@pytest.mark.linter
def test_flake8():
    main_with_errors = pytest.importorskip('ament_flake8.main').main_with_errors
    rc, errors = main_with_errors(argv=LINTED)
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
