"""The installed layout: console scripts, ament index, share/ files, lib/ executables."""

import os
from pathlib import Path
import sys

import pytest

PACKAGE = 'bearing_health'
REPO = Path(__file__).resolve().parents[1]
PREFIX = Path(sys.prefix)
EXECUTABLES = ('vibration_source', 'defect_estimator')


def _require_venv_layout():
    if not (PREFIX / 'share' / 'ament_index').is_dir():
        pytest.skip('not running from the ROS venv (no share/ament_index under sys.prefix)')


@pytest.mark.parametrize('name', EXECUTABLES + ('bearing-health',))
def test_console_scripts_in_bin_and_lib(name):
    _require_venv_layout()
    for folder in (PREFIX / 'bin', PREFIX / 'lib' / PACKAGE):
        script = folder / name
        assert script.exists(), f'{script} missing (run make venv)'
        assert os.access(script, os.X_OK)


def test_ament_layout():
    _require_venv_layout()
    share = PREFIX / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (share / PACKAGE / 'package.xml').is_file()
    configs = sorted(path.name for path in (share / PACKAGE / 'config').glob('*.yaml'))
    assert {'default_6205.yaml', 'cwru_relay.yaml', 'roller_nu209.yaml'} <= set(configs)


def test_package_share_directory(monkeypatch):
    _require_venv_layout()
    packages = pytest.importorskip('ament_index_python.packages')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(PREFIX))
    share = Path(packages.get_package_share_directory(PACKAGE))
    assert (share / 'config' / 'default_6205.yaml').is_file()
    assert Path(packages.get_package_prefix(PACKAGE)) == PREFIX


def test_config_files_use_ros_parameters_form():
    yaml = pytest.importorskip('yaml')
    for path in sorted((REPO / 'config').glob('*.yaml')):
        content = yaml.safe_load(path.read_text())
        # ('/**/': in any namespace: a bare node name misses a namespaced node, silently.)
        assert set(content) <= {'/**/vibration_source', '/**/defect_estimator'}, path.name
        for node, body in content.items():
            assert set(body) == {'ros__parameters'}, (path.name, node)


def test_launch_file_describes_both_nodes():
    pytest.importorskip('launch_ros')
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        'launch_file', REPO / 'launch' / 'bearing_health.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    assert len(description.entities) == 4


def test_launch_file_compiles():
    source = (REPO / 'launch' / 'bearing_health.launch.py').read_text()
    compile(source, 'bearing_health.launch.py', 'exec')
