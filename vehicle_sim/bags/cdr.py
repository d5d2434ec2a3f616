"""ros2msg schema parsing and CDR decoding, plain Python + numpy, no ROS needed: the one place
that reads serialized ROS messages (bags, and the node's Float64 commands).

`Schema(type_name, text)` parses an MCAP ros2msg schema (the root definition followed by
``====\\nMSG: pkg/Name`` sections). `decode(data)` gives a nested dict; `layout(data)` walks one
message and returns where each primitive field sits, which lets `Table` pull whole columns out
of many equally laid-out messages at once with numpy (the fast path of `check` and `export`).
`float64_data(raw)` reads a std_msgs/Float64 without a schema (the node's command hot path).

Every encapsulation a DDS writer may put in front of a ROS message is read (ENCAPSULATIONS):
CDR (XCDR1) and XCDR2, big and little endian; XCDR2 either PLAIN (final types) or DELIMITED
(appendable types: a DHEADER, the byte size of what follows, before every struct). XCDR2 aligns
8-byte primitives to 4 only, and puts a DHEADER before every sequence or array of non-primitive
elements. Parameter-list encapsulations (mutable types, which ROS messages never are) are refused.
"""
from __future__ import annotations

import re
import struct
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput

_PRIMS = {  # name -> (struct code, size)
    'bool': ('?', 1), 'byte': ('B', 1), 'char': ('B', 1), 'uint8': ('B', 1), 'int8': ('b', 1),
    'int16': ('h', 2), 'uint16': ('H', 2), 'int32': ('i', 4), 'uint32': ('I', 4),
    'int64': ('q', 8), 'uint64': ('Q', 8), 'float32': ('f', 4), 'float64': ('d', 8),
}
_NP = {'bool': 'u1', 'byte': 'u1', 'char': 'u1', 'uint8': 'u1', 'int8': 'i1', 'int16': 'i2',
       'uint16': 'u2', 'int32': 'i4', 'uint32': 'u4', 'int64': 'i8', 'uint64': 'u8',
       'float32': 'f4', 'float64': 'f8'}
_SEPARATOR = re.compile(r'^=+\s*$', re.M)
_FIELD = re.compile(r'^\s*([A-Za-z0-9_/]+)(<=\d+)?(\[(<=)?(\d*)\])?\s+([A-Za-z0-9_]+)(.*)$')


# encapsulation identifier (the first two header bytes, DDS-XTypes 1.3 7.6.3.1.2) ->
# (struct byte order, XCDR version, DELIMITED: a DHEADER before every struct)
ENCAPSULATIONS = {
    b'\x00\x00': ('>', 1, False),    # CDR_BE
    b'\x00\x01': ('<', 1, False),    # CDR_LE
    b'\x00\x06': ('>', 2, False),    # PLAIN_CDR2_BE
    b'\x00\x07': ('<', 2, False),    # PLAIN_CDR2_LE
    b'\x00\x08': ('>', 2, True),     # DELIMITED_CDR2_BE
    b'\x00\x09': ('<', 2, True),     # DELIMITED_CDR2_LE
}
HEADER_LEN = 4          # encapsulation id and options; alignment counts from after it

# std_msgs/Float64 by encapsulation: its one double right after the header, or after the
# DHEADER of a DELIMITED encapsulation
_FLOAT64 = {enc: (order + 'd', HEADER_LEN + (4 if delimited else 0))
            for enc, (order, _, delimited) in ENCAPSULATIONS.items()}


class CdrError(InvalidInput):
    """A message does not match its schema (short, or malformed)."""


def encapsulation(data: bytes) -> tuple[str, int, bool]:
    """(byte order, XCDR version, delimited) of serialized bytes; CdrError if not known."""
    enc = ENCAPSULATIONS.get(bytes(data[:2]))
    if enc is None:
        if len(data) < HEADER_LEN:
            raise CdrError('message shorter than its CDR header')
        raise CdrError(f'unsupported CDR encapsulation 0x{bytes(data[:2]).hex()}')
    return enc


def float64_data(raw: bytes) -> float | None:
    """The data field of a serialized std_msgs/Float64, or None if these bytes are not one."""
    fmt, offset = _FLOAT64.get(bytes(raw[:2]), ('', 0))
    if not fmt or len(raw) < offset + 8:
        return None
    return struct.unpack_from(fmt, raw, offset)[0]


@dataclass(frozen=True)
class Field:
    name: str
    type: str            # primitive name, 'string', 'wstring' or 'pkg/Name'
    array: str           # '' scalar, 'fixed', 'seq'
    length: int          # fixed length or bound (0: unbounded)


def _norm(name: str) -> str:
    parts = name.split('/')
    if len(parts) == 3:
        return f'{parts[0]}/{parts[2]}'
    return name


def parse_definitions(type_name: str, text: str) -> dict[str, list[Field]]:
    """pkg/Name -> fields, for the root type and every MSG: section."""
    sections = _SEPARATOR.split(text)
    out: dict[str, list[Field]] = {}
    for i, section in enumerate(sections):
        lines = section.strip('\n').split('\n')
        if i == 0:
            name = _norm(type_name)
        else:
            while lines and not lines[0].strip():
                lines.pop(0)
            if not lines or not lines[0].startswith(('MSG:', 'IDL:')):
                continue
            if lines[0].startswith('IDL:'):
                raise CdrError(f'IDL schemas are not supported ({lines[0][5:].strip()})')
            name = _norm(lines.pop(0)[4:].strip())
        pkg = name.split('/')[0]
        fields = []
        for line in lines:
            m = _FIELD.match(line.split('#', 1)[0].rstrip())
            if not m:
                continue
            typ, _bound, arr, le, num, fname, rest = m.groups()
            if rest.lstrip().startswith('='):
                continue                      # a constant
            if typ == 'Header':
                typ = 'std_msgs/Header'
            elif typ not in _PRIMS and typ not in ('string', 'wstring') and '/' not in typ:
                typ = f'{pkg}/{typ}'
            typ = _norm(typ)
            if arr is None:
                fields.append(Field(fname, typ, '', 0))
            elif le or not num:
                fields.append(Field(fname, typ, 'seq', int(num) if num else 0))
            else:
                fields.append(Field(fname, typ, 'fixed', int(num)))
        out[name] = fields
    return out


class Schema:
    """A parsed message type; decode CDR bytes of it."""

    def __init__(self, type_name: str, text: str):
        self.type_name = type_name
        self.root = _norm(type_name)
        self.defs = parse_definitions(type_name, text)
        if self.root not in self.defs:
            raise CdrError(f'no definition for {type_name}')
        for fields in self.defs.values():
            for f in fields:
                if f.type not in _PRIMS and f.type not in ('string', 'wstring') \
                        and f.type not in self.defs:
                    raise CdrError(f'{type_name}: definition of {f.type} missing from schema')

    # --- decoding to Python values
    def decode(self, data: bytes) -> dict:
        r = _Reader(data)
        return r.struct(self.defs, self.root)

    # --- layout: where each primitive leaf of this message is
    def layout(self, data: bytes) -> tuple[list[tuple[str, str, int]], list[int]]:
        """([(column name, primitive type, byte offset)], [offsets of length prefixes]).

        Strings appear as ('name', 'string', offset of first char) with the length prefix in
        the second list; sequences are expanded per element with [i] in the name."""
        r = _Reader(data, record=True)
        r.struct(self.defs, self.root)
        return r.leaves, r.lengths


class _Reader:
    def __init__(self, data: bytes, record: bool = False):
        if len(data) < HEADER_LEN:
            raise CdrError('message shorter than its CDR header')
        self.buf = bytes(data)
        self.e, version, self.delimited = encapsulation(self.buf)
        self.little = self.e == '<'
        self.xcdr2 = version == 2
        self.max_align = 4 if self.xcdr2 else 8
        self.pos = HEADER_LEN
        self.record = record
        self.leaves: list[tuple[str, str, int]] = []
        self.lengths: list[int] = []
        self.path: list[str] = []

    def align(self, n: int) -> None:
        n = min(n, self.max_align)
        rem = (self.pos - HEADER_LEN) % n
        if rem:
            self.pos += n - rem

    def dheader(self) -> int:
        """Read an XCDR2 DHEADER; the offset where what it delimits ends."""
        end = self.u32()
        end += self.pos
        if end > len(self.buf):
            raise CdrError('DHEADER runs past the end of the message')
        return end

    def skip_to(self, end: int) -> None:
        """Past a delimited part: a newer writer's extra members are skipped."""
        if self.pos > end:
            raise CdrError('members run past their DHEADER')
        self.pos = end

    def prim(self, typ: str):
        code, size = _PRIMS[typ]
        self.align(size)
        end = self.pos + size
        if end > len(self.buf):
            raise CdrError('message is shorter than its schema')
        if self.record:
            self.leaves.append(('.'.join(self.path), typ, self.pos))
        (v,) = struct.unpack_from(self.e + code, self.buf, self.pos)
        self.pos = end
        return v

    def u32(self) -> int:
        self.align(4)
        if self.pos + 4 > len(self.buf):
            raise CdrError('message is shorter than its schema')
        if self.record:
            self.lengths.append(self.pos)
        (v,) = struct.unpack_from(self.e + 'I', self.buf, self.pos)
        self.pos += 4
        return v

    def string(self, wide: bool = False) -> str:
        n = self.u32()
        start = self.pos
        size = n * (4 if wide else 1)
        if start + size > len(self.buf):
            raise CdrError('string runs past the end of the message')
        raw = self.buf[start:start + size]
        self.pos = start + size
        if self.record:
            self.leaves.append(('.'.join(self.path), 'string', start))
        if wide:
            return raw.decode('utf-32-le' if self.little else 'utf-32-be').rstrip('\x00')
        return raw.rstrip(b'\x00').decode('utf-8', errors='replace')

    def value(self, defs, typ: str):
        if typ in _PRIMS:
            return self.prim(typ)
        if typ in ('string', 'wstring'):
            return self.string(typ == 'wstring')
        return self.struct(defs, typ)

    def struct(self, defs, typ: str) -> dict:
        end = self.dheader() if self.delimited else None
        out = self._members(defs, typ)
        if end is not None:
            self.skip_to(end)
        return out

    def _members(self, defs, typ: str) -> dict:
        fields = defs[typ]
        if not fields:
            self.prim('uint8')
            return {}
        out = {}
        for f in fields:
            self.path.append(f.name)
            if f.array == '':
                out[f.name] = self.value(defs, f.type)
            else:
                end = self.dheader() if self.xcdr2 and f.type not in _PRIMS else None
                n = f.length if f.array == 'fixed' else self.u32()
                if n > len(self.buf):
                    raise CdrError(f'{f.name}: sequence length {n} exceeds the message size')
                if f.type in _PRIMS and not self.record:
                    code, size = _PRIMS[f.type]
                    if n:
                        self.align(size)
                    end = self.pos + n * size
                    if end > len(self.buf):
                        raise CdrError('message is shorter than its schema')
                    vals = list(struct.unpack_from(f'{self.e}{n}{code}', self.buf, self.pos))
                    self.pos = end
                    out[f.name] = vals
                else:
                    vals = []
                    base = self.path.pop()
                    for i in range(n):
                        self.path.append(f'{base}[{i}]')
                        vals.append(self.value(defs, f.type))
                        self.path.pop()
                    self.path.append(base)
                    out[f.name] = vals
                if end is not None:
                    self.skip_to(end)
            self.path.pop()
        return out


def flatten(value, prefix: str = '', out: dict | None = None) -> dict:
    """Nested decode() result -> {'a.b[0].c': leaf}."""
    out = {} if out is None else out
    if isinstance(value, dict):
        for k, v in value.items():
            flatten(v, f'{prefix}.{k}' if prefix else k, out)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            flatten(v, f'{prefix}[{i}]', out)
    else:
        out[prefix] = value
    return out


def columns(schema: Schema, rows: np.ndarray) -> dict[str, np.ndarray] | None:
    """Columns of equally sized messages rows (n, L) uint8, or None if their layouts differ.

    The layout of the first row is used for all once every length prefix (string and sequence
    sizes) is checked to be identical in every row."""
    if rows.shape[0] == 0:
        return {}
    first = rows[0].tobytes()
    leaves, lengths = schema.layout(first)
    if not (rows[:, :2] == rows[0, :2]).all():
        return None
    for pos in lengths:
        if not (rows[:, pos:pos + 4] == rows[0, pos:pos + 4]).all():
            return None
    little = encapsulation(first)[0] == '<'
    out: dict[str, np.ndarray] = {}
    for name, typ, pos in leaves:
        if typ == 'string':
            (n,) = struct.unpack_from('<I' if little else '>I', first, pos - 4)
            raw = rows[:, pos:pos + n]
            if (raw == raw[0]).all():
                out[name] = np.full(rows.shape[0], first[pos:pos + n].rstrip(b'\x00').decode(
                    'utf-8', 'replace'), dtype=object)
            else:
                out[name] = np.array([bytes(r).rstrip(b'\x00').decode('utf-8', 'replace')
                                      for r in raw], dtype=object)
            continue
        size = _PRIMS[typ][1]
        dt = np.dtype(_NP[typ]).newbyteorder('<' if little else '>')
        out[name] = np.ascontiguousarray(rows[:, pos:pos + size]).view(dt).reshape(-1) \
            .astype(dt.newbyteorder('='))
    return out
