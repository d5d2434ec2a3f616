"""Rewrite the parameter table in README.md from vehicle_sim/params.py (run after changing SCHEMA)."""
import pathlib
import re

from vehicle_sim.params import markdown_table

readme = pathlib.Path(__file__).resolve().parent.parent / 'README.md'
text = readme.read_text()
new = re.sub(r'(<!-- params-table-start -->\n).*?(\n<!-- params-table-end -->)',
             lambda m: m.group(1) + markdown_table() + m.group(2), text, flags=re.S)
readme.write_text(new)
