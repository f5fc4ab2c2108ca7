"""ament_copyright, where it is installed (it is not on PyPI, so it skips in the venv)."""

import pytest


@pytest.mark.linter
def test_copyright():
    main = pytest.importorskip('ament_copyright.main', reason='ament_copyright is not installed '
                               '(not on PyPI); it runs under colcon test on a Jazzy install').main
    assert main(argv=['bearing_health', 'test', '--exclude', 'test/data']) == 0
