"""metadata.yaml through PyYAML (rosbag2_yaml.to_yaml): the same document, in yaml-cpp's layout.

Expectations: the reference bags' metadata.yaml files (committed, written by the hand-written
yaml-cpp-style emitter this replaced) come out byte for byte; any document of the kinds a bag's
metadata holds parses back to itself (PyYAML's own loader, and rosbags' reader in test_recorder).
"""
import pathlib

import pytest
import yaml
from hypothesis import given, settings, strategies as st

from vehicle_sim.bags.metadata import to_yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_reference_metadata_yaml_byte_for_byte():
    files = sorted((ROOT / 'bags').glob('ref_*/metadata.yaml'))
    assert len(files) >= 3
    for f in files:
        text = f.read_text()
        assert to_yaml(yaml.safe_load(text)) == text, f


scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**63, 2**63 - 1),
                    st.text(st.characters(blacklist_categories=('Cs', 'Cc')), max_size=20),
                    st.sampled_from(['', 'true', 'null', '~', '-1', '1.5', 'a: b', '# x', '- x',
                                     'y', 'no', '"', "'", 'line\nbreak', ' lead', 'trail ']))
keys = st.text(st.characters(whitelist_categories=('Ll', 'Lu', 'Nd'), whitelist_characters='_'),
               min_size=1, max_size=12)
documents = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(keys, inner, min_size=1, max_size=4)),
    max_leaves=20)


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(st.dictionaries(keys, documents, min_size=1, max_size=5))
def test_any_metadata_document_parses_back_to_itself(doc):
    assert yaml.safe_load(to_yaml(doc)) == doc
