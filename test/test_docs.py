"""The README documents every parameter exactly as the schema defines it."""
import pathlib
import re

from vehicle_sim.params import SCHEMA, markdown_table

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_readme_parameter_table_matches_schema():
    text = (ROOT / 'README.md').read_text()
    table = re.search(r'<!-- params-table-start -->\n(.*?)\n<!-- params-table-end -->', text, re.S)
    assert table, 'README.md lost its parameter table markers'
    assert table.group(1) == markdown_table(), \
        'README parameter table is stale: run .venv/bin/python tools/update_readme_params.py'
    for spec in SCHEMA:
        assert f'| `{spec.name}` |' in table.group(1)


def test_readme_quick_start_commands_exist():
    text = (ROOT / 'README.md').read_text()
    for script in ('run.sh', 'test.sh'):
        assert f'./{script}' in text
        assert (ROOT / script).stat().st_mode & 0o111, f'{script} is not executable'
    assert 'bash test.sh' in (ROOT / '.ci' / 'run').read_text()
