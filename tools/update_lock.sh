#!/usr/bin/env bash
# Regenerate requirements.lock: the exact version of every distribution (transitive included) that
# this machine's pip resolves for requirements.txt plus the package's own install_requires, as a
# fresh install would (--ignore-installed: what is in .venv does not matter). Run it after every
# change of requirements.txt or setup.py install_requires, then commit the lock:
#     bash tools/update_lock.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
[ -x "$PY" ] || PY=python3
report=$(mktemp)
trap 'rm -f "$report"' EXIT
"$PY" -m pip install --quiet --dry-run --ignore-installed --report "$report" \
  -r requirements.txt . 2>&1 | grep -v '^WARNING: Location' >&2 || true
"$PY" - "$report" <<'PYEOF'
import json, re, sys
report = json.load(open(sys.argv[1]))
pins = {}
for item in report['install']:
    meta = item['metadata']
    name = re.sub(r'[-_.]+', '-', meta['name']).lower()
    if name != 'vehicle-sim':
        pins[name] = meta['version']
if not pins:
    sys.exit('update_lock: pip resolved nothing')
with open('requirements.lock', 'w') as out:
    out.write('# Exact versions of every dependency of vehicle_sim (requirements.txt + setup.py\n'
              '# install_requires, transitive included), as pip resolves them. Used as constraints\n'
              '# by tools/bootstrap.sh (and so CI). Generated: do not edit; regenerate with\n'
              '#     bash tools/update_lock.sh\n')
    for name in sorted(pins):
        out.write(f'{name}=={pins[name]}\n')
print(f'requirements.lock: {len(pins)} pinned distributions')
PYEOF
