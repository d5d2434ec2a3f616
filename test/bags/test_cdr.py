"""CDR decoding in every encapsulation a DDS writer may use (vehicle_sim.bags.cdr).

The bytes are packed here by the rules of DDS-XTypes 1.3 (7.4.3): XCDR1 aligns each primitive
to its size; XCDR2 aligns 8-byte primitives to 4, puts a DHEADER (byte size of what follows)
before every sequence of non-primitive elements and, in the DELIMITED encapsulation, before
every struct. One message of each kind must decode to the same values.
"""
from __future__ import annotations

import struct

import numpy as np
import pytest

from vehicle_sim.bags.cdr import CdrError, Schema, columns, float64_data

TEXT = '''int32 a
float64 b
Inner[] items
string s
================================================================================
MSG: t/Inner
uint8 k
float64 v
'''
VALUE = {'a': -3, 'b': 2.5, 'items': [{'k': 1, 'v': 0.25}, {'k': 2, 'v': -8.0}], 's': 'hi'}


class _Packer:
    def __init__(self, order: str, version: int, delimited: bool):
        self.e, self.v2, self.delimited = order, version == 2, delimited
        self.buf = bytearray()

    def align(self, n: int) -> None:
        n = min(n, 4) if self.v2 else n
        self.buf += bytes(-len(self.buf) % n)

    def put(self, code: str, value) -> None:
        self.align(struct.calcsize(code))
        self.buf += struct.pack(self.e + code, value)

    def open(self):
        self.align(4)
        self.buf += bytes(4)
        return len(self.buf)

    def close(self, start: int) -> None:
        struct.pack_into(self.e + 'I', self.buf, start - 4, len(self.buf) - start)

    def inner(self, item) -> None:
        d = self.open() if self.delimited else None
        self.put('B', item['k'])
        self.put('d', item['v'])
        if d is not None:
            self.close(d)

    def root(self, v) -> bytes:
        d = self.open() if self.delimited else None
        self.put('i', v['a'])
        self.put('d', v['b'])
        seq = self.open() if self.v2 else None      # items are structs: not primitive
        self.put('I', len(v['items']))
        for item in v['items']:
            self.inner(item)
        if seq is not None:
            self.close(seq)
        raw = v['s'].encode() + b'\x00'
        self.put('I', len(raw))
        self.buf += raw
        if d is not None:
            self.close(d)
        return bytes(self.buf)


ENCODINGS = {0: ('>', 1, False), 1: ('<', 1, False), 6: ('>', 2, False), 7: ('<', 2, False),
             8: ('>', 2, True), 9: ('<', 2, True)}


def packed(kind: int, value=VALUE) -> bytes:
    return bytes([0, kind, 0, 0]) + _Packer(*ENCODINGS[kind]).root(value)


@pytest.mark.parametrize('kind', sorted(ENCODINGS))
def test_every_encapsulation_decodes_to_the_same_values(kind):
    assert Schema('t/msg/Root', TEXT).decode(packed(kind)) == VALUE


def test_xcdr2_layouts_by_hand():
    """The packer's offsets, checked against the rules by hand for two layouts."""
    # XCDR1: b at 8, items' length at 16, elements at 20/24 and 32/40, s at 48
    assert len(packed(1)) == 4 + 48 + 4 + 3
    # DELIMITED_CDR2: root DHEADER at 0, a 4, b 8 (aligned to 4), items DHEADER 16, length 20,
    # element DHEADERs at 24 and 40, s at 56; 'hi\0' ends at 63
    raw = packed(9)
    assert len(raw) == 4 + 63
    body = raw[4:]
    assert struct.unpack_from('<I', body, 0)[0] == 59
    assert struct.unpack_from('<d', body, 8)[0] == 2.5
    assert struct.unpack_from('<II', body, 16) == (36, 2)
    assert struct.unpack_from('<IBxxxd', body, 24) == (12, 1, 0.25)


@pytest.mark.parametrize('kind', sorted(ENCODINGS))
def test_columns_of_equal_layout_rows_in_every_encapsulation(kind):
    values = [dict(VALUE, a=i, b=i * 0.5) for i in range(5)]
    rows = np.array([np.frombuffer(packed(kind, v), np.uint8) for v in values])
    cols = columns(Schema('t/msg/Root', TEXT), rows)
    assert cols['a'].tolist() == list(range(5))
    assert cols['b'].tolist() == [i * 0.5 for i in range(5)]
    assert cols['items[1].v'].tolist() == [-8.0] * 5
    assert cols['s'].tolist() == ['hi'] * 5


def test_a_delimited_struct_longer_than_its_schema_is_skipped_past():
    """A newer writer's extra member at the end of an appendable struct is skipped (DHEADER)."""
    schema = Schema('t/msg/P', 'int32 a\nint32 b\n')
    raw = b'\x00\x09\x00\x00' + struct.pack('<Iiii', 12, 1, 2, 99)
    assert schema.decode(raw) == {'a': 1, 'b': 2}
    with pytest.raises(CdrError, match='DHEADER'):
        schema.decode(b'\x00\x09\x00\x00' + struct.pack('<Iii', 40, 1, 2))


@pytest.mark.parametrize('header', [b'\x00\x02\x00\x00', b'\x00\x0b\x00\x00', b'\x01\x01\x00\x00'])
def test_parameter_list_and_unknown_encapsulations_are_refused(header):
    with pytest.raises(CdrError, match='unsupported CDR encapsulation'):
        Schema('t/msg/P', 'int32 a\n').decode(header + bytes(8))


def test_float64_data_agrees_with_the_schema_decoder():
    schema = Schema('std_msgs/msg/Float64', 'float64 data\n')
    for kind in sorted(ENCODINGS):
        order, version, delimited = ENCODINGS[kind]
        body = (struct.pack(order + 'I', 8) if delimited else b'') + struct.pack(order + 'd', 1.5)
        raw = bytes([0, kind, 0, 0]) + body
        assert float64_data(raw) == schema.decode(raw)['data'] == 1.5
    assert float64_data(b'\x00\x01\x00') is None
