"""The model hash (docs/fixed-point.md, "Model hash").

SHA-256 over a canonical byte string of everything that affects the integer outputs;
the first 8 bytes are the model hash (16 lower-case hex digits).
"""

from __future__ import annotations

import hashlib
import struct

import numpy as np

from smartcup.fixedpoint.constants import HEAD_CODES
from smartcup.fixedpoint.intmodel import IntModel


def canonical_bytes(model: IntModel) -> bytes:
    """magic "SCIM", format version (u8), number of dense layers L (u8), dims (L+1 x u16 LE),
    head code (u8, sincos = 1), input shifts (n_in x u8), then per layer: W int8 row-major
    (out, in), B int32 LE, and for hidden layers M int32 LE and S u8. Format 2 appends the
    cup: n (u8), eq. 1 shift (u8), dead-band shift (u8), cx (n x i16 LE), cy (n x i16 LE),
    the channel map (n x u8) and the body offset in cdeg (u16 LE)."""
    parts = [b"SCIM", struct.pack("<BB", model.format_version, len(model.layers))]
    parts.append(struct.pack(f"<{len(model.dims)}H", *model.dims))
    parts.append(struct.pack("<B", HEAD_CODES[model.head]))
    parts.append(np.asarray(model.in_shift, dtype=np.uint8).tobytes())
    for lay in model.layers:
        parts.append(np.ascontiguousarray(lay.w, dtype=np.int8).tobytes())
        parts.append(np.asarray(lay.b, dtype="<i4").tobytes())
        if lay.hidden:
            parts.append(np.asarray(lay.m, dtype="<i4").tobytes())
            parts.append(np.asarray(lay.s, dtype=np.uint8).tobytes())
    if model.format_version >= 2:
        e = model.eq1
        parts.append(struct.pack("<BBB", e.n, e.shift, e.db_shift))
        parts.append(struct.pack(f"<{e.n}h", *e.cx))
        parts.append(struct.pack(f"<{e.n}h", *e.cy))
        parts.append(bytes(int(c) for c in model.channel_map))
        parts.append(struct.pack("<H", model.body_offset_cdeg))
    return b"".join(parts)


def model_hash_bytes(model: IntModel) -> bytes:
    """The 8-byte model hash."""
    return hashlib.sha256(canonical_bytes(model)).digest()[:8]


def model_hash(model: IntModel) -> str:
    """The model hash as 16 lower-case hex digits."""
    return model_hash_bytes(model).hex()
