"""requirements.lock pins every dependency exactly; the venv was installed from it; the package
itself stays unpinned (a plain `pip install .` wheel).

The requirement names are read from requirements.txt and from setup.py's install_requires (with
ast, not by running it), independently of tools/update_lock.sh that writes the lock.
"""
import ast
import email.parser
import importlib.metadata
import pathlib
import re
import subprocess
import sys
import zipfile

import pytest
from packaging.requirements import Requirement

ROOT = pathlib.Path(__file__).resolve().parents[1]


def normalise(name: str) -> str:
    return re.sub(r'[-_.]+', '-', name).lower()           # PEP 503


def lock() -> dict[str, str]:
    pins = {}
    for number, line in enumerate((ROOT / 'requirements.lock').read_text().splitlines(), 1):
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r'([A-Za-z0-9][A-Za-z0-9._-]*)==([A-Za-z0-9.+!_-]+)', line)
        assert m, f'requirements.lock:{number}: {line!r} is not an exact pin name==version'
        assert normalise(m[1]) not in pins, f'requirements.lock:{number}: {m[1]} pinned twice'
        pins[normalise(m[1])] = m[2]
    return pins


def requirements_txt() -> list[Requirement]:
    out = []
    for line in (ROOT / 'requirements.txt').read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            out.append(Requirement(line))
    return out


def install_requires() -> list[Requirement]:
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'install_requires':
            return [Requirement(r) for r in ast.literal_eval(node.value)]
    raise AssertionError('setup.py has no install_requires')


def test_lock_pins_every_requirement():
    pins = lock()
    wanted = requirements_txt() + install_requires()
    assert len(wanted) > 5
    missing = sorted({r.name for r in wanted if normalise(r.name) not in pins})
    assert not missing, f'not in requirements.lock: {missing}; run bash tools/update_lock.sh'
    for r in wanted:   # a range written in requirements.txt must admit the pinned version
        assert r.specifier.contains(pins[normalise(r.name)], prereleases=True), (r, pins)


def test_lock_pins_the_dependencies_of_every_pinned_distribution():
    """Transitive closure: each installed pinned distribution's own requirements are pinned."""
    pins = lock()
    env = {'extra': ''}
    for name in pins:
        for text in importlib.metadata.requires(name) or ():
            req = Requirement(text)
            if req.marker is not None and not req.marker.evaluate(env):
                continue
            assert normalise(req.name) in pins, f'{name} needs {req.name}, not in the lock'


def test_venv_has_the_locked_versions():
    """tools/bootstrap.sh installs with the lock as constraints: so the suite runs on these."""
    wrong = {}
    for name, version in lock().items():
        try:
            installed = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            installed = None
        if installed != version:
            wrong[name] = (installed, version)
    assert not wrong, f'installed != locked (re-run bash tools/bootstrap.sh): {wrong}'


@pytest.fixture(scope='module')
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp('wheel')
    result = subprocess.run([sys.executable, '-m', 'pip', 'wheel', '--quiet', '--no-deps',
                             '--no-build-isolation', '-w', str(out), str(ROOT)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    (path,) = out.glob('vehicle_sim-*.whl')
    return path


@pytest.mark.slow
def test_plain_wheel_is_unpinned(wheel):
    with zipfile.ZipFile(wheel) as z:
        meta_name = next(n for n in z.namelist() if n.endswith('.dist-info/METADATA'))
        meta = email.parser.Parser().parsestr(z.read(meta_name).decode())
    requires = [Requirement(r) for r in meta.get_all('Requires-Dist') or ()]
    runtime = {normalise(r.name) for r in requires if r.marker is None}
    assert runtime == {normalise(r.name) for r in install_requires()}
    assert all(not r.specifier for r in requires), f'pinned in the wheel: {requires}'
