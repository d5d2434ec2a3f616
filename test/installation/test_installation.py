"""vehicle_sim/installation/: where an install finds its default car, and whether its numba cache
holds the node's kernels. A copy of the package in a temporary install layout (`<prefix>/lib/
pythonX.Y/site-packages/vehicle_sim`), imported by a subprocess, stands for an install."""
from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PY = f'python{sys.version_info[0]}.{sys.version_info[1]}'


@pytest.fixture(scope='module')
def prefix(tmp_path_factory) -> pathlib.Path:
    """An install prefix holding a copy of the package's sources only (no numba cache)."""
    prefix = tmp_path_factory.mktemp('install') / 'prefix'
    shutil.copytree(ROOT / 'vehicle_sim', prefix / 'lib' / PY / 'site-packages/vehicle_sim',
                    ignore=shutil.ignore_patterns('__pycache__'))
    return prefix


def ask(prefix: pathlib.Path, code: str, env: dict | None = None) -> list[str]:
    """Run code with the copied package first on sys.path; its printed words."""
    site = prefix / 'lib' / PY / 'site-packages'
    result = subprocess.run([sys.executable, '-c', f'import sys; sys.path.insert(0, {str(site)!r})'
                             f'\nimport vehicle_sim; assert vehicle_sim.__file__.startswith('
                             f'{str(site)!r}), vehicle_sim.__file__\n{code}'],
                            capture_output=True, text=True, env=env, cwd=prefix.parent)
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


DEFAULT = 'from vehicle_sim.installation import share; print(share.default_params_file())'


def test_default_car_of_the_install_comes_first(prefix, tmp_path):
    own = prefix / 'share/vehicle_sim/config/default.yaml'
    own.parent.mkdir(parents=True)
    shutil.copy(ROOT / 'config/default.yaml', own)
    other = tmp_path / 'overlay'          # another install on AMENT_PREFIX_PATH
    (other / 'share/ament_index/resource_index/packages').mkdir(parents=True)
    (other / 'share/ament_index/resource_index/packages/vehicle_sim').write_text('')
    (other / 'share/vehicle_sim/config').mkdir(parents=True)
    (other / 'share/vehicle_sim/config/default.yaml').write_text('/**: {}\n')
    env = dict(os.environ, AMENT_PREFIX_PATH=str(other))
    try:
        assert ask(prefix, DEFAULT, env) == [str(own)]
        own.unlink()      # not installed with the package: the ament index's
        assert ask(prefix, DEFAULT, env) == [str(other / 'share/vehicle_sim/config/default.yaml')]
    finally:
        shutil.rmtree(prefix / 'share', ignore_errors=True)


def test_no_default_car_is_one_error_naming_where_it_looked(prefix):
    env = dict(os.environ, AMENT_PREFIX_PATH='')
    words = ask(prefix, 'from vehicle_sim.installation import share\ntry:\n    '
                'share.default_params_file()\nexcept share.VehicleSimError as exc:\n    '
                'print(exc)', env)
    line = ' '.join(words)
    assert line.startswith("the package's config/default.yaml is not installed (looked in: ")
    assert str(prefix / 'share/vehicle_sim/config/default.yaml') in line


CACHED = ('from vehicle_sim.installation import kernels\n'
          'print(kernels.node_kernels_cached(), *kernels.cache_dirs())')


def test_a_fresh_install_knows_its_cache_is_empty_and_a_filled_one_is_used(prefix):
    """The stamp is the kernel sources' content, not their path or mtime: the checkout's cache
    (filled by bootstrap) copied into the install serves it (what colcon's hook relies on, as
    the kernels compile where they are installed)."""
    site = prefix / 'lib' / PY / 'site-packages/vehicle_sim'
    words = ask(prefix, CACHED)
    assert words == ['False', str(site / 'model/__pycache__')]
    filled = list((ROOT / 'vehicle_sim/model/__pycache__').glob('*.nb[ci]'))
    if not filled:
        pytest.skip('the checkout has no numba cache (tools/bootstrap.sh fills it)')
    try:
        for f in filled:
            shutil.copy2(f, site / 'model/__pycache__' / f.name)
        assert ask(prefix, CACHED)[0] == 'True'
    finally:
        shutil.rmtree(site / 'model/__pycache__')
