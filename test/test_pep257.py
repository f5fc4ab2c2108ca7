"""ament_pep257 docstring conventions over the package."""

import pytest

LINTED = ['bearing_health', 'tools']


@pytest.mark.linter
def test_pep257():
    main = pytest.importorskip('ament_pep257.main').main
    assert main(argv=LINTED) == 0, 'Found code style errors / warnings'
